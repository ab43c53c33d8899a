"""Evaluating decoders against ground truth: metrics, synthetic scenarios, comparison plots."""
