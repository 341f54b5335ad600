# The 2-D comparison task: three Gaussian spots in the unit box (the utility is a known density,
# so Fast Ergodic Search can run on it too).
# Run:  emmd compare --spec examples/mixture_box.yaml --methods emmd,fes,smc,hedac --horizon 100
domain:
  box: {lo: [0, 0], hi: [1, 1]}
utility:
  - {type: gaussian, center: [0.3, 0.3], sigma: 0.08, weight: 1.0}
  - {type: gaussian, center: [0.75, 0.65], sigma: 0.06, weight: 1.0}
  - {type: gaussian, center: [0.25, 0.8], sigma: 0.05, weight: 1.0}
sampling: {count: 4000}
