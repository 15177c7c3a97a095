# The shipped recipe, three seeds:
#   python -m training.sweep training/sweeps/three_seeds.yaml
# Two trials on a 2-core machine: seeds 0 and 1 as one two-seed ensemble (stacked networks),
# seed 2 alone, each on one core. With more cores, seeds_per_trial: 1 (a trial per seed).
name: three_seeds
base: training/configs/ddpg_paper.yaml
seeds: [0, 1, 2]
seeds_per_trial: 2
configs:
  - name: ddpg_paper
