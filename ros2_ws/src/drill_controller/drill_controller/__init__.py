"""drill_controller."""
