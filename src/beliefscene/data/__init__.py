"""Heatmap datasets: their format on disk and how they are built from scenes."""
