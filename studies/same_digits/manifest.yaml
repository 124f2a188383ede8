# What this study is, how it ran and what it read when; its cells are read from the runs
# (python scripts/study_manifest.py <study dir>), not typed.
name: same_digits
question: 'Replays of committed runs'' starts on other machines: do they train the same digits? (records of scripts/same_digits.py;
  no runs)'
records: same_digits.jsonl
interim_looks: []
tree_compares:  # scripts/compare_trees.py: a refactor's tree against its base, worktrees, threads=1, case 2, this machine
  - {record: tree_compare_9e9b42a.jsonl, base: 9e9b42a, change: the package layout and runtime redesign}
  - {record: tree_compare_7e97729_contract.jsonl, base: 7e97729, head: 8404ab2, change: the algorithm contract (base-class populations, typed contracts, checkpoint key)}
