"""Motion planning: the Planner over the compiled OMPL core, its options, path timing."""
