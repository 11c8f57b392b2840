"""Small SSD-style single-shot fruit detector in torch (backbone, anchors, loss)."""
