"""Perception: ENet-SAD lane segmentation from camera images.

render (synthetic RGB frames and CULane labels from the maps) -> dataset (random training roads,
the built-in held-out scenes) -> augment, enet, train (PyTorch, training only) -> segmenter
(ONNX through onnxruntime at run time) -> the lane pipeline (hybridtrack.lanes). culane reads and
writes the CULane format; metric and evaluate give the CULane F1.
"""
