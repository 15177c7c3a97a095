"""The comparison of recorded runs behind `ros2 run kcs_experiments compare`: loading (the
recordings and their metrics), analysis (PD-ILOS vs DDPG per case), tables (Markdown) and
figures (matplotlib)."""
