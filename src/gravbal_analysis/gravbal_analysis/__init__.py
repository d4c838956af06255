"""gravbal analysis: gravity-balance analysis of robot manipulators.

Sources: Cheng 2011 (PUMA 560), Baradat et al. 2008 (Delta). Sub-packages, from the bottom up:

* ``core``: request errors and checks, the acceleration radius, package files;
* ``models``: the robot-description loader and the robot models;
* ``mechanisms``: counterweights, parallelograms, the pantograph and their designs;
* ``robots``: every robot behind one interface (model, mechanisms, sizing);
* ``analysis``: radii, ageing, wear, deterioration, workspace maps, service life;
* ``live``: the live nodes' per-state core;
* ``bag``: rosbag2-layout MCAP bags;
* ``nodes``: the rclpy nodes (the only place, with ``cli``, that imports rclpy);
* ``cli``: the ``gravbal`` command and the demo.
"""
