"""hypergoal-export: checkpoint to ONNX bundle (issue: export)."""
