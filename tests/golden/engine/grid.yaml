# tests/test_engine_golden.py: the base config of the golden `hexgait sweep`
simulation: {recall_steps: 8}
