"""Building blocks: image and proprio encoders, MLPs, the HyPoGen hypernetwork, the functional target MLP."""
