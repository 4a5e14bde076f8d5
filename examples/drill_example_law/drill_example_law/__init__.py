"""An example plugin law (see law.py)."""
