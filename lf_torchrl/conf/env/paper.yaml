# The game of docs/spec.md#the-game-3 with the project's defaults for what the paper leaves open.
defaults:
  - /schema/env@_here_

n_followers: 3
max_steps: 50            # episodes end by truncation only
init_range: 1.0          # agents start uniform in [-1, 1]^2, at rest
view_radius: 0.5         # followers see the prey only strictly within this distance
follower_sees_leader: false
comm_force: 0.3          # push of a command on each follower (a tenth of a predator's accel)
num_obstacles: 0
obstacle_size: 0.2
predator: {size: 0.075, accel: 3.0, max_speed: 1.0, mass: 1.0}
prey: {size: 0.05, accel: 4.0, max_speed: 1.3, mass: 1.0, waypoint_offset: 0.5, arrive_radius: 0.05}
physics: {dt: 0.1, damping: 0.25, contact_force: 100.0, contact_margin: 0.001, integrator: mpe}
capture: {respawn: false}
