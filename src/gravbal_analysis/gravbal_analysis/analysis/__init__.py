"""Analysis over the robots and mechanisms: acceleration radius with and without a balancer,
maneuverability ratio, kinematic errors, ageing and wear, deterioration, workspace maps and
service life (Cheng 2011), and the checked entry points the services wrap."""
