"""For colcon, whose python package type needs a setup.py; pip reads pyproject.toml alone."""

from setuptools import setup

setup()
