"""Bringup of the drill-string simulator: launch file, configuration, scenarios, the scenario
runner."""
