"""Studies of the drill-string simulator: each writes a document in docs/ from runs of the graph or
the core."""
