"""ftc_arm_ros: adaptive fault-tolerant control of a planar 2-DoF arm (Darajat et al. 2026)."""

__version__ = "0.1.0"
