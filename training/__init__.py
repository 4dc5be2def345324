"""PyTorch side: encoder, hypernetwork, target MLP, losses, trainer (issue: training)."""
