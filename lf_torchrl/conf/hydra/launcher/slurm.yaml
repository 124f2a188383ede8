# SLURM through submitit (pip install -e '.[cluster]'): lf-train -m hydra/launcher=slurm hydra.launcher.partition=<p> ...
# One job per run (or per population, experiment.seeds=S). Sized from lf-bench train on a 2-core machine
# (benchmarks/records/train.json): a one-seed paper run ~7 min, a 10-seed bf16 population ~40 min; the replay
# buffers take 0.85 GiB a seed. SLURM's SIGTERM (preemption, time limit) checkpoints every seed at the end
# of the batch; rerun the sweep with resume=auto to finish it.
defaults:
  - submitit_slurm

cpus_per_task: ${slurm_cpus:${threads}}  # = threads (auto or follow ask for 2)
tasks_per_node: 1
timeout_min: 60
mem_gb: ${slurm_mem_gb:${experiment.seeds},${oc.select:algo.buffer_size,0}}  # 2 GB + the buffers (0.85 GiB a seed at 1e6)
