site_name: lf-torchrl
site_description: The Leader-Follower predator-prey game with abstract commands, on TorchRL
docs_dir: docs
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - The game, specified: spec.md
  - The environment: environment.md
  - Training and populations: training.md
  - Algorithms: algorithms.md
  - Evaluation and the channel: analysis.md
  - Precision: precision.md
  - Checkpoints and preemption: checkpoints.md
  - Configuration: config.md
  - Scaling out: scaling.md
  - Reproducibility and provenance: reproducibility.md
  - Performance: performance.md
