"""A run: the loop, what it is built from, the experiment around it, replay, checkpoints, logs, provenance."""
