# The shipped recipe, three seeds, one trial per seed (one core each):
#   python -m training.sweep training/sweeps/three_seeds.yaml
name: three_seeds
base: training/configs/ddpg_paper.yaml
seeds: [0, 1, 2]
configs:
  - name: ddpg_paper
