"""The data file and its reading (Cheng 2011 Tables 2-4)."""
import numpy as np
import pytest

from gravbal_analysis.models.description import load_description

from conftest import random_postures


def _std_dh(theta, d, a, alpha):
    """Cheng eq. (12), standard D-H, written out independently of the package."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


# Table 2 as printed: (d_i, a_i, alpha_i)
TABLE2 = [(0.0, 0.0, -90.0), (0.2435, 0.4318, 0.0), (-0.0934, 0.0, 90.0), (0.4331, -0.0203, -90.0)]


def test_table2_printed_rows_and_stored_reading_give_the_same_wrist(puma, rng):
    """Table 2 read as standard D-H (eqs. 12-13, theta_4 = 0) puts the wrist centre where the
    stored modified-D-H reading does, for every posture."""
    Q = random_postures(rng, 50)
    P = puma.end_position(Q)
    for q, p in zip(Q, P):
        T = np.eye(4)
        for (d, a, alpha), th in zip(TABLE2, [*q, 0.0]):
            T = T @ _std_dh(th, d, a, np.radians(alpha))
        assert np.allclose(T[:3, 3], p, atol=1e-12)


def test_table_values_are_loaded_verbatim(puma_desc):
    j = {x.name: x for x in puma_desc.joints}
    assert [x.torque_limit for x in puma_desc.joints] == [97.6, 186.4, 89.4]
    assert j['joint_2'].mass == 17.4 and j['joint_3'].mass == 4.8
    assert j['joint_2'].r == (0.068, 0.006, 0.2275)
    assert puma_desc.point_masses[0].mass == 1.25


def test_total_mass(puma):
    assert sum(i.mass for i in puma.model.inertias) == pytest.approx(17.4 + 4.8 + 1.25, abs=1e-12)


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_description('no_such_robot')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: x\njoints: [{name: j}]\n')
    with pytest.raises(ValueError, match='malformed'):
        load_description(str(bad))
