# A MotionPlanRequest as robowflex writes it (MotionBenchMaker's requestNNNN.yaml).
start_state:
  joint_state:
    name: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint, finger_joint]
    position: [0.1, -1.2, 1.3, -0.4, 1.5, 0.0, 0.02]
goal_constraints:
  - joint_constraints:
      - joint_name: shoulder_pan_joint
        position: 0.8
      - joint_name: shoulder_lift_joint
        position: -0.9
        tolerance_above: 0.001
        tolerance_below: 0.001
      - joint_name: elbow_joint
        position: 1.1
      - joint_name: wrist_1_joint
        position: -0.2
      - joint_name: wrist_2_joint
        position: 1.4
      - joint_name: wrist_3_joint
        position: 0.3
planner_id: RRTConnectkConfigDefault
group_name: manipulator
num_planning_attempts: 1
allowed_planning_time: 5
max_velocity_scaling_factor: 0
max_acceleration_scaling_factor: 0
