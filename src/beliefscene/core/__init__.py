"""The data model, labels, errors, atomic files, the grid contract, heatmaps and the hiding rule."""
