# A 2-D search area (metres) with two hot spots and a no-go zone.
# Run:  emmd plan --spec examples/box_hotspots.yaml -o path.csv --preview path.png
domain:
  box: {lo: [0, 0], hi: [100, 60]}        # the area itself; also the robot's bounds
utility:                                   # terms add up, then exclude zones zero them
  - {type: uniform, weight: 0.2}           # a little everywhere
  - {type: gaussian, center: [25, 40], sigma: 8, weight: 3}    # sigma is a length (m)
  - {type: gaussian, center: [75, 20], sigma: 12, weight: 2}
  - {type: exclude, lo: [45, 0], hi: [55, 30]}                 # utility zero in this box
sampling: {count: 3000, seed: 1}
robot:
  start: [2, 2]                            # first waypoint (equality constraint)
  max_step: 2.5                            # |x[t+1] - x[t]| <= 2.5 m
horizon: 200
solver: {max_iter: 300}
bandwidth: auto                            # 0.6 x spacing of 200 well-spread samples
