# tests/test_engine_golden.py: E1, 5 poses x 8 recalls
experiments:
  recall: {poses: 5, steps: 8, within_steps: 6}
