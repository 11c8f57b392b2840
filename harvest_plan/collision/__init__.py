"""Collision models: conservative capsule fits of robot links and the Python collision checker."""
