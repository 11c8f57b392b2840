"""Harvest motions: grasps from below, approach/insert/twist/retreat, harvest problem sets."""
