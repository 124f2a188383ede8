# What this study is, how it ran and what it read when; its cells are read from the runs
# (python scripts/study_manifest.py <study dir>), not typed.
name: same_digits
question: 'Replays of committed runs'' starts on other machines: do they train the same digits? (records of scripts/same_digits.py;
  no runs)'
records: same_digits.jsonl
interim_looks: []
