"""Planning scenes: primitives in `world`, MoveIt scene I/O, the generated V-trellis orchard."""
