"""Run tools of the drill-string simulator: recorder, replay, reports, bag recovery, live view."""
