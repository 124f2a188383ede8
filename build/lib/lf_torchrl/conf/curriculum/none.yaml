# No curriculum: the prey escapes from the first episode.
defaults:
  - /schema/curriculum@_here_

episodes: 0
