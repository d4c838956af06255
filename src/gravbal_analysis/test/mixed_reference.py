"""The mixed PUMA 560 derived by hand (not a test module): Cheng's eqs. 3 and 9-11 with the
model's Table 4 first moments, this test's Pinocchio model of the mixed arm and its spring
torques. Used by test_mixed_mechanisms.py and the workspace test test/test_mixed_mechanisms.py.
"""
import numpy as np
import pinocchio as pin

CW_PG = 'joint_2:counterweight,joint_3:parallelogram'    # shoulder counterweight, elbow spring
PG_CW = 'joint_2:parallelogram,joint_3:counterweight'    # shoulder spring, elbow counterweight
G = 9.81
# Table 4 first moments in the joints' frames (x, y across the axis z), as test_balancers.py:
# the upper arm 17.4 kg at (0.068, 0.006); the forearm 4.8 kg at (0, -0.070) with the wrist
# 1.25 kg at (-0.0203, -0.4141); the elbow at a_2 = 0.4318 m along the upper arm's x
M_UPPER, M_FORE = 17.4, 4.8 + 1.25
S_UPPER = 17.4 * np.array([0.068, 0.006, 0.0])
S_FORE = 4.8 * np.array([0.0, -0.070, 0.0]) + 1.25 * np.array([-0.0203, -0.4141, 0.0])
ELBOW = np.array([0.4318, 0.0, 0.0])
WC = (0.2, 0.05)                   # Table 5: wc_1, wc_2 (m)
LP, LC = (0.2, 0.2), (0.3, 0.2)    # Table 6 (m)


def spec_map(spec):
    """{joint: mechanism} of a spec's pairs."""
    return dict(p.split(':') for p in spec.split(','))


def by_hand(spec):
    """{joint: (kind, size, direction in the joint's frame)} of the mixed PUMA, Cheng eqs. 3,
    9-11 from the tip inward. The elbow's mechanism carries the forearm with the wrist (S_FORE);
    the shoulder's carries the upper arm (S_UPPER) plus everything the elbow carries lumped at
    the elbow: the forearm and wrist (6.05 kg) and, when the elbow has a counterweight, that
    counterweight too (eq. 3's sum over cm_j + m_j; eq. 9's l_1 sum m_j): a spring on the elbow
    adds no mass (eq. 11, massless auxiliary links), so a shoulder counterweight over an elbow
    spring is eq. 3 with cm_2 = 0."""
    out = {}
    elbow, shoulder = spec['joint_3'], spec['joint_2']
    n3 = np.linalg.norm(S_FORE)
    if elbow == 'counterweight':
        cm2 = n3 / WC[1]                                   # eq. 3, i = 2
        out['joint_3'] = ('counterweight', cm2, -S_FORE / n3)
    else:
        out['joint_3'] = ('spring', G * n3 / (LP[1] * LC[1]), S_FORE / n3)   # eq. 10
        cm2 = 0.0
    S2 = S_UPPER + (M_FORE + cm2) * ELBOW
    n2 = np.linalg.norm(S2)
    if shoulder == 'counterweight':
        out['joint_2'] = ('counterweight', n2 / WC[0], -S2 / n2)             # eq. 3, i = 1
    else:
        out['joint_2'] = ('spring', G * n2 / (LP[0] * LC[0]), S2 / n2)       # eqs. 9, 11
    return out


def mixed_model(robot, spec):
    """This test's Pinocchio model of the mixed arm: the unbalanced model plus the
    counterweights of ``by_hand``, and its springs (joint, k, lp, lc, u)."""
    model = pin.Model(robot.model.model)
    springs = []
    for i, (joint, (kind, size, u)) in enumerate(
            sorted(by_hand(spec_map(spec)).items())):
        jid = model.getJointId(joint)
        if kind == 'counterweight':
            model.inertias[jid] = model.inertias[jid] + pin.Inertia(
                size, WC[i] * u, np.zeros((3, 3)))
        else:
            springs.append((jid, size, LP[i], LC[i], u))
    return model, springs


def spring_torque(model, springs, q):
    """tau_j = k lc lp z . (a_j x w), w = R_i u, for the joints j up to the spring's joint i
    (the derivative of -k lc lp z . w; D-H joints turn about their frames' z)."""
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    z = np.array([0.0, 0.0, 1.0])
    tau = np.zeros(model.nv)
    for jid, k, lp, lc, u in springs:
        w = data.oMi[jid].rotation @ u
        for j in range(1, jid + 1):
            assert model.joints[j].shortname() == 'JointModelRZ'
            a = data.oMi[j].rotation @ z
            tau[j - 1] += k * lc * lp * z @ np.cross(a, w)
    return tau


def wear_ratios_by_hand(robot, spec=None, g=9.81):
    """Cheng's wear ratios of the shoulder-counterweight, elbow-spring PUMA (CW_PG), by hand.

    Pin 2 (a2) carries the subtree's weight with the shoulder counterweight, no spring:
    (m_upper + m_fore + cm_1) / (m_upper + m_fore). Pin 3 (d4) carries |W_3 + F_s| + |F_s| with
    the elbow spring's force F_s = k (lp z - lc w), averaged over the default region (41 x 41
    postures); the unbalanced pin carries |W_3|."""
    spec = CW_PG if spec is None else spec
    cm1 = by_hand(spec_map(spec))['joint_2'][1]
    a2 = (M_UPPER + M_FORE + cm1) / (M_UPPER + M_FORE)
    model, ((jid, k, lp, lc, u),) = mixed_model(robot, spec)
    data = model.createData()
    z = np.array([0.0, 0.0, 1.0])
    W3 = -M_FORE * g * z
    forces = []
    for q2 in np.linspace(-0.8, 0.2, 41):
        for q3 in np.linspace(1.9, 2.9, 41):
            pin.forwardKinematics(model, data, np.array([0.0, q2, q3]))
            F = k * (lp * z - lc * data.oMi[jid].rotation @ u)
            forces.append(np.linalg.norm(W3 + F) + np.linalg.norm(F))
    return a2, np.mean(forces) / np.linalg.norm(W3)
