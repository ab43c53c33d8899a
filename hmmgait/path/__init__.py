"""The path the walker took: Algorithm 2 (trajectory integration) and skeleton placement."""
