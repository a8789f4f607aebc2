"""Portable exports of a trained policy (ONNX; the TorchScript export is in the runner)."""
