# No curriculum: the prey escapes from the first episode.
defaults:
  - curriculum_schema

episodes: 0
