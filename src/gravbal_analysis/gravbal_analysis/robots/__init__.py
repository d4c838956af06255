"""Every robot behind one interface: its model, the mechanisms it supports and how they are
sized, as the analyser, the balancer and the simulator use it."""
