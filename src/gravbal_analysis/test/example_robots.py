"""The test robots of issue 10 and independent references for them.

URDFs of the ``example-robot-data`` package (PyPI, pinned in requirements.txt): the UR5 (6
joints), the xArm7 (7 joints, robot name UF_ROBOT) and the Panda (7 arm joints; its two finger
joints are off the chain), and gravbal's own data/puma560.urdf. The references use Pinocchio on
the full URDF model (every joint, off-chain ones at 0) and brute force, not gravbal's code.
"""
from __future__ import annotations

import itertools
from importlib.metadata import distribution
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize
from scipy.spatial import ConvexHull

DATA = Path(__file__).resolve().parents[1] / 'data'
URDFS = {'ur5': 'ur_description/urdf/ur5_robot.urdf',
         'xarm7': 'xarm_description/urdf/xarm7.urdf',
         'panda': 'panda_description/urdf/panda.urdf'}
#: robot name (the service name, <robot name>) and joint count of each test robot
EXPECTED = {'ur5': ('ur5', 6), 'xarm7': ('UF_ROBOT', 7), 'panda': ('panda', 7),
            'puma560': ('puma560', 3)}


def robots_dir() -> Path:
    return Path(distribution('example-robot-data').locate_file(
        'cmeel.prefix/share/example-robot-data/robots'))


def urdf_path(name: str) -> str:
    if name == 'puma560':
        return str(DATA / 'puma560.urdf')
    return str(robots_dir() / URDFS[name])


def random_postures(robot, rng, n):
    """Postures inside the robot's position limits (within [-pi, pi])."""
    lo, hi = robot.position_limits
    lo, hi = np.clip(lo, -np.pi, np.pi), np.clip(hi, -np.pi, np.pi)
    return rng.uniform(lo, hi, (n, robot.nq))


class FullModel:
    """Pinocchio's model of the whole URDF (buildModelFromUrdf, or a model given; continuous
    joints as (cos, sin) pairs, every joint off the chain at its neutral position 0) and the
    chain's rows of its M, g, c + g, end-point J and Jd qd."""

    def __init__(self, path, chain, frame: str):
        self.model = pin.buildModelFromUrdf(path) if isinstance(path, str) else path
        self.data = self.model.createData()
        self.joints = [self.model.joints[self.model.getJointId(j)] for j in chain]
        self.frame = self.model.getFrameId(frame)

    def q(self, q_chain):
        q = pin.neutral(self.model)
        for j, x in zip(self.joints, q_chain):
            if j.nq == 2:
                q[j.idx_q:j.idx_q + 2] = np.cos(x), np.sin(x)
            else:
                q[j.idx_q] = x
        return q

    def v(self, v_chain):
        v = np.zeros(self.model.nv)
        for j, x in zip(self.joints, v_chain):
            v[j.idx_v] = x
        return v

    @property
    def cols(self):
        return [j.idx_v for j in self.joints]

    def gravity(self, q):
        return pin.computeGeneralizedGravity(self.model, self.data, self.q(q))[self.cols]

    def terms(self, q, v=None):
        """M, c + g, g, J, Jd qd of the chain at (q, v)."""
        m, d, c = self.model, self.data, self.cols
        qf = self.q(q)
        vf = self.v(np.zeros(len(q)) if v is None else v)
        M = pin.crba(m, d, qf)
        M = np.triu(M) + np.triu(M, 1).T
        nle = pin.nonLinearEffects(m, d, qf, vf)
        g = pin.computeGeneralizedGravity(m, d, qf)
        J = pin.computeFrameJacobian(m, d, qf, self.frame,
                                     pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
        pin.forwardKinematics(m, d, qf, vf, np.zeros(m.nv))
        jdqd = pin.getFrameClassicalAcceleration(
            m, d, self.frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear
        return M[np.ix_(c, c)], nle[c], g[c], J[:, c], np.array(jdqd)


def image(M, J, bias, jdqd, limits):
    """A = J M^-1 L, a0 = Jd qd - J M^-1 bias, written out."""
    JMi = J @ np.linalg.inv(M)
    return JMi @ np.diag(limits), jdqd - JMi @ bias


def _sphere(theta, phi):
    return np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi),
                     np.cos(theta)], -1)


def brute_ellipsoid(A, a0):
    """Largest origin-centred ball in {A u + a0 : ||u|| <= 1}: the minimum over unit directions
    d of its support function d . a0 + ||A^T d|| (dense grid on the sphere, then a polish)."""
    th, ph = np.meshgrid(np.linspace(0, np.pi, 240), np.linspace(0, 2 * np.pi, 480))
    D = _sphere(th, ph).reshape(-1, 3)
    h = D @ a0 + np.linalg.norm(D @ A, axis=1)
    k = int(np.argmin(h))

    def f(x):
        d = _sphere(x[0], x[1])
        return d @ a0 + np.linalg.norm(A.T @ d)
    x0 = [np.arccos(np.clip(D[k, 2], -1, 1)), np.arctan2(D[k, 1], D[k, 0])]
    res = minimize(f, x0, method='Nelder-Mead',
                   options=dict(xatol=1e-12, fatol=1e-14, maxiter=20000))
    return max(0.0, min(res.fun, h[k]))


def brute_box(A, a0):
    """Largest origin-centred ball in the zonotope {A u + a0 : |u_i| <= 1}: the convex hull of
    its 2^n vertices (qhull), the smallest distance to a facet plane."""
    S = np.array(list(itertools.product((-1.0, 1.0), repeat=A.shape[1])))
    hull = ConvexHull(S @ A.T + a0)
    normals, offsets = hull.equations[:, :3], hull.equations[:, 3]   # n . x + b <= 0
    dist = -offsets / np.linalg.norm(normals, axis=1)
    return max(0.0, float(dist.min()))
