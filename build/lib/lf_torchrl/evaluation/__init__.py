"""What a trained team does: greedy play and captures, policy files, the channel analysis, videos."""
