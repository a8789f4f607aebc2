# The default run with legs blind to each other (issue 35): `env.neighbourhood_k: 0`, so each joint agent sees
# its own joint, its own leg's ground contact and the hull, and nothing of the other leg. The only inter-leg
# channels left are the coordination network and the body's mechanics; the critic keeps the full state (it is
# used in training only).
env:
  neighbourhood_k: 0
