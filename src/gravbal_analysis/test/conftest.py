import numpy as np
import pytest

from gravbal_analysis.analysis.requests import make_analyzer
from gravbal_analysis.models.serial_arm import ArmModel
from gravbal_analysis.models.description import load_description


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
