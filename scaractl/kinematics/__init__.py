"""The SCARA arm: its configuration, forward and inverse kinematics, joint limits."""
