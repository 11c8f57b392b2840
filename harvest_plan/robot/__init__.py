"""Robot models: URDF loading (Pinocchio + Coal), the dual-arm robot, closed-form UR IK."""
