"""The dual-arm harvest executive: cycles, timelines, arm assignment, audit and the run report."""
