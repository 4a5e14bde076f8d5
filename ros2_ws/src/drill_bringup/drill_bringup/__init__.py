"""drill_bringup."""
