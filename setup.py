"""ament_python build of ftc_arm_ros; console scripts land in lib/ftc_arm_ros for ros2 run."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "ftc_arm_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml")),
        (f"share/{PACKAGE}/config/faults", sorted(glob("config/faults/*.yaml"))),
        # ros2 launch ftc_arm_ros ftc_arm.launch.xml (or .launch.py) finds them here.
        (f"share/{PACKAGE}/launch", sorted(glob("launch/*.launch.xml") + glob("launch/*.launch.py"))),
    ],
    python_requires=">=3.10",
    # ROS wheels are deliberately absent: on a ROS machine rclpy comes from the ROS install;
    # the Makefile installs the PyPI wheels where ROS is absent (requirements.txt).
    install_requires=["numpy", "PyYAML", "rosbags>=0.11", "matplotlib>=3.8", "setuptools"],
    zip_safe=True,
    maintainer="ftc_arm_ros developers",
    maintainer_email="dev@ftc-arm-ros.invalid",
    description="Adaptive fault-tolerant control of a 2-DoF arm as ROS 2 nodes",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "ftc_arm = ftc_arm_ros.cli:main",
            "arm_plant = ftc_arm_ros.nodes.arm_plant:main",
            "trajectory_generator = ftc_arm_ros.nodes.trajectory_generator:main",
            "ftc_controller = ftc_arm_ros.nodes.ftc_controller:main",
            "fault_injector = ftc_arm_ros.nodes.fault_injector:main",
            "bag_recorder = ftc_arm_ros.nodes.bag_recorder:main",
            "fault_detector = ftc_arm_ros.nodes.fault_detector:main",
        ],
    },
)
