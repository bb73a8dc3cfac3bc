"""The patch networks (3DMatch, RIO single- and multi-scale), their checkpoints, training
pairs and triplet training."""
