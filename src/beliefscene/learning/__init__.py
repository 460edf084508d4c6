"""Learning: batches, models, the run folder, checkpoints, training, inference, metrics and evaluation."""
