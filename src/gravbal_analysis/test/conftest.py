import numpy as np
import pytest

from gravbal_analysis.analysis.requests import make_analyzer
from gravbal_analysis.models.serial_arm import ArmModel
from gravbal_analysis.models.description import load_description
from gravbal_analysis.models.parallel_drive import ParallelDriveModel


@pytest.fixture(scope='session')
def puma_desc():
    return load_description('puma560')


@pytest.fixture(scope='session')
def puma(puma_desc):
    return ArmModel(puma_desc)


@pytest.fixture(scope='session')
def analyzer():
    return make_analyzer('puma560', 'physical')


@pytest.fixture(scope='session')
def thesis_analyzer():
    return make_analyzer('puma560', 'thesis')


@pytest.fixture
def rng():
    return np.random.default_rng(20111213)


def random_postures(rng, n):
    """Postures in the PUMA's joint range, away from the elbow singularity."""
    Q = rng.uniform([-np.pi, -2.6, -0.8], [np.pi, 0.6, 3.9], (n, 3))
    return Q


@pytest.fixture(scope='session')
def delta_desc():
    """The Delta of Baradat et al. 2008 with the reconstruction documented in data/delta.yaml."""
    return load_description('delta')


@pytest.fixture(scope='session')
def delta(delta_desc):
    from gravbal_analysis.models.delta import DeltaModel
    return DeltaModel(delta_desc)


PLANAR_ROWS = (0, 2)       # Mahjoub's arms move in the x-z plane


def mahjoub_model(name, payload=None):
    """A parallel-drive arm of Mahjoub 1990 (data file ``name``), with payload mp [kg]."""
    return ParallelDriveModel(load_description(name), payload)


def branch_postures(rng, n, margin=0.15):
    """Absolute link angles (th1, th2) of the elbow branch th1 - th2 in (margin, pi - margin):
    away from the singular stretched and folded postures."""
    th1 = rng.uniform(-np.pi, np.pi, n)
    return np.stack([th1, th1 - rng.uniform(margin, np.pi - margin, n)], axis=1)


#: the PUMA 560 with mechanisms mixed per joint (issue 22): a shoulder counterweight with an
#: elbow spring, and the reverse
MIXED = ('joint_2:counterweight,joint_3:parallelogram',
         'joint_2:parallelogram,joint_3:counterweight')
