"""A user's plugin module: importing it registers the test's torsion spring (a node's
``mechanism_modules: [torsion_plugin]``, with this directory on PYTHONPATH)."""
from gravbal_analysis.mechanisms import registry

from torsion_mechanism import TorsionMechanism

registry.register(TorsionMechanism)
