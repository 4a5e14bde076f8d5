"""Drill-string plant: ROS-free physics core and the plant node.

The core modules (``parameters``, ``model``, ``friction``, ``integrator``,
``equilibria``, ``regimes``, ``simulate``) import only numpy and PyYAML.
"""
