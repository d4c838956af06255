"""gravbal analysis core: gravity-balance analysis of robot manipulators.

Pure Python over Pinocchio and numpy (no rclpy outside the ``*_node`` modules, ``client`` and
``demo``). Sources: Cheng 2011 (PUMA 560), Baradat et al. 2008 (Delta).
"""
