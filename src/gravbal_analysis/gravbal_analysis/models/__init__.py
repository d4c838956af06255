"""Robot models: the one loader of robot data files and the kinematic and dynamic models built
from them (serial arms over Pinocchio, the Delta in closed form)."""
