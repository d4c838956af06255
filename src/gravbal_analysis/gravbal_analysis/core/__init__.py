"""The pure core every other part uses: request errors and checks, the acceleration radius, and
the lookup of installed package files. No robot and no ROS here."""
