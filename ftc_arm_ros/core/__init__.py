"""Pure numerical core: arm model, faults, controllers, simulation and metrics.

Nothing in this package imports rclpy, so it runs and tests on any Python with numpy.
"""
