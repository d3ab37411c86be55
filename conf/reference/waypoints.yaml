# reference=waypoints: minimum-jerk moves through waypoints drawn from reference.seed in the cosine's
# range, back to the start pose, with rests; no faster than the cosine's peak speed (docs/model.md).
family: waypoints
waypoints:
  count: 4                # waypoints per cycle
  rest: 0.5               # s at each
  min_move: 0.5           # s, the shortest move
