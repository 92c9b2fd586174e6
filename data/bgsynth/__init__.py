"""Synthetic borescope frames with exact ground truth (boregrid test data)."""
