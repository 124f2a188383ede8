# What this study is, how it ran and what it read when; its cells are read from the runs
# (python scripts/study_manifest.py <study dir>), not typed.
name: readings
question: 'Which readings of what the paper leaves open reproduce its claims: a column per reading of MADDPG, and IDDPG, MAPPO,
  IPPO, MASAC and ISAC under the paper reading.'
commands: [scripts/one_footing_study.sh 0a2c651 1 <cell> ...  (the paper column and the fixed-n top-ups), scripts/ppo_study.sh
    556891d 1 'mappo ippo'  (the on-policy columns), lf-report sweep=studies/readings paper=studies/paper_grid]
report: results.md
columns: [paper, respawn, narrow_view, respawn_narrow, prose_case3, iddpg, mappo, ippo, masac, isac]
also: [studies/max_entropy]  # the max-entropy columns (MASAC, ISAC) are that study's runs; its interim looks come with them
intro: Each reading column is MADDPG under one reading of what the paper leaves open (docs/spec.md#readings), the full
  protocol (45,000 episodes, 100,000 greedy steps); the algorithm columns train under the paper reading, IDDPG, MASAC and
  ISAC with MADDPG's budget, MAPPO and IPPO with their own (20,000 episodes), each evaluated for 100,000 greedy steps
describe: {iddpg: the paper reading with decentralised critics, mappo: 'the paper reading trained by MAPPO (on-policy, centralised
    values; its own protocol, docs/algorithms.md)', ippo: the paper reading trained by IPPO (MAPPO with each value seeing its own agent
    only), masac: 'the paper reading trained by MASAC (soft actor-critic, twin centralised critics; studies/max_entropy)',
  isac: the paper reading trained by ISAC (MASAC with each critic seeing its own agent only)}
interim_looks:
- cells: [narrow_view x case1, narrow_view x case3, respawn x case1, respawn x case2, respawn x case3, respawn x noncom, respawn_narrow
      x case1, respawn_narrow x case2, respawn_narrow x case3, respawn_narrow x noncom, iddpg x case1, iddpg x noncom]
  what: 5 seeds trained and analysed, then 5 more because a verdict's p fell between 0.01 and 0.2
  by_p: true
- cells: [narrow_view x case2, narrow_view x noncom, prose_case3 x case3, iddpg x case2, iddpg x case3]
  what: 5 seeds trained and analysed, then 5 more, a top-up decided whatever the p
  by_p: false
cells:
- reading: narrow_view
  reward: case1
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [5d62748, f8c5887]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
- reading: narrow_view
  reward: case2
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [061990d, 0a2c651]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
- reading: narrow_view
  reward: case3
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [061990d]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
- reading: narrow_view
  reward: noncom
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [035453f, 0a2c651]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
- reading: paper
  reward: case1
  algo: iddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [26953e7, 420d68f]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
- reading: paper
  reward: case1
  algo: ippo
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [e635c5f]
  footings: [n1 fp32 AVX512 (bf16 emulated)]
  processes:
  - [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
- reading: paper
  reward: case1
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [0a2c651]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
- reading: paper
  reward: case1
  algo: mappo
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [e635c5f]
  footings: [n1 fp32 AVX512 (bf16 emulated)]
  processes:
  - [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
- reading: paper
  reward: case2
  algo: iddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [0a2c651, 46de42b]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
- reading: paper
  reward: case2
  algo: ippo
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [e635c5f]
  footings: [n1 fp32 AVX512 (bf16 emulated)]
  processes:
  - [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
- reading: paper
  reward: case2
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [0a2c651]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
- reading: paper
  reward: case2
  algo: mappo
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [e635c5f]
  footings: [n1 fp32 AVX512 (bf16 emulated)]
  processes:
  - [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
- reading: paper
  reward: case3
  algo: iddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [0a2c651, 46de42b]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
- reading: paper
  reward: case3
  algo: ippo
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [e635c5f]
  footings: [n1 fp32 AVX512 (bf16 emulated)]
  processes:
  - [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
- reading: paper
  reward: case3
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [0a2c651]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
- reading: paper
  reward: case3
  algo: mappo
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [e635c5f]
  footings: [n1 fp32 AVX512 (bf16 emulated)]
  processes:
  - [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
- reading: paper
  reward: noncom
  algo: iddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [26953e7, 46de42b]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
- reading: paper
  reward: noncom
  algo: ippo
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [5d67bbf]
  footings: [n1 fp32 AVX512 (bf16 emulated)]
  processes:
  - [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
- reading: paper
  reward: noncom
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [0a2c651]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
- reading: paper
  reward: noncom
  algo: mappo
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [5d67bbf]
  footings: [n1 fp32 AVX512 (bf16 emulated)]
  processes:
  - [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
- reading: prose_case3
  reward: case3
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [061990d, 0a2c651]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
- reading: respawn
  reward: case1
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [061990d, 26953e7]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
- reading: respawn
  reward: case2
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [f8c5887]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
- reading: respawn
  reward: case3
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [26953e7, f8c5887]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
- reading: respawn
  reward: noncom
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [061990d, 420d68f]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
- reading: respawn_narrow
  reward: case1
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [26953e7]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
- reading: respawn_narrow
  reward: case2
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [26953e7]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
- reading: respawn_narrow
  reward: case3
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [26953e7]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
- reading: respawn_narrow
  reward: noncom
  algo: maddpg
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  commits: [26953e7]
  footings: [n1 bf16 AVX512+AMX]
  processes:
  - [0, 1, 2, 3, 4]
  - [5, 6, 7, 8, 9]
