"""The learners: batched actors and critics, and the MADDPG loss."""
