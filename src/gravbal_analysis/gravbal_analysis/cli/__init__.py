"""The ``gravbal`` command: bring-up of the suite, the demo, bag inspection and repair."""
