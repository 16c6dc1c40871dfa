# tests/test_engine_golden.py: E3/E4, 2 fault models, 2 seeds, 8 recalls
simulation: {recall_steps: 8}
experiments:
  sweep: {fault_models: [periodic, burst], counts: [0, 1, 3], intervals: [1, 4], interval_count: 2, seeds: 2, batch_episodes: 2}
