# @package _global_
# experiment=smoke for an off-policy algorithm: a smaller batch and warm-up, so that updates happen at all.
algo:
  batch_size: 64
  learning_starts: 400
  buffer_size: 5000  # LazyTensorStorage allocates it whole: keep smoke checkpoints small
