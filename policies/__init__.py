"""Controllers: scripted terrain-aware schedulers (``scripted``) and RL agents (``rl``)."""
