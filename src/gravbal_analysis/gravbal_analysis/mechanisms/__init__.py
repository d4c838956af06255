"""Balancing mechanisms: counterweights and springs with auxiliary parallelograms (Cheng 2011),
the Delta's pantograph force (Baradat et al. 2008), and the designs that size them."""
