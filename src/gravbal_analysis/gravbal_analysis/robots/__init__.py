"""Robots: the one loader of robot data files and the models built from them (serial arms over
Pinocchio, the Delta in closed form)."""
