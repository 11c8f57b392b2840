# MoveIt planning scene (moveit_msgs/PlanningScene layout) used by tests/test_scene.py.
name: test_scene
robot_model_name: dual_arm
fixed_frame_transforms:
  - header: {frame_id: world}
    child_frame_id: table
    transform:
      translation: {x: 1.0, y: 0.5, z: 0.7}
      # 90 degrees about z, rounded as people write it (normalised with a warning)
      rotation: {x: 0.0, y: 0.0, z: 0.7071, w: 0.7071}
  - header: {frame_id: table}
    child_frame_id: tray
    transform:
      translation: {x: 0.0, y: 0.0, z: 0.1}
      rotation: {x: 0.0, y: 0.0, z: 0.0, w: 1.0}
allowed_collision_matrix:
  entry_names: [fruit, upper_ee, upper_wrist_3_link, lower_ee]
  entry_values:
    - enabled: [false, true, false, false]
    - enabled: [true, false, true, false]
    - enabled: [false, true, false, false]
    - enabled: [false, false, false, false]
  default_entry_names: [net]
  default_entry_values: [true]
world:
  collision_objects:
    - id: crate
      header: {frame_id: table}
      pose:
        position: {x: 0.2, y: 0.0, z: 0.0}
        orientation: {x: 0.0, y: 0.0, z: 0.0, w: 1.0}
      primitives:
        - type: 1
          dimensions: [0.4, 0.3, 0.2]
        - type: CYLINDER
          dimensions: [0.5, 0.02]
      primitive_poses:
        - position: {x: 0.0, y: 0.0, z: 0.1}
          orientation: {x: 0.0, y: 0.0, z: 0.0, w: 1.0}
        - position: {x: 0.0, y: 0.1, z: 0.0}
          # 90 degrees about x: the cylinder axis (local z) points along table -y
          orientation: {x: 0.7071067811865476, y: 0.0, z: 0.0, w: 0.7071067811865476}
      operation: 0
    - id: fruit
      header: {frame_id: world}
      pose:
        position: {x: 0.3, y: 0.8, z: 1.5}
        orientation: {x: 0.0, y: 0.0, z: 0.0, w: 1.0}
      primitives:
        - {type: 2, dimensions: [0.045]}
      operation: ADD
    - id: net
      header: {frame_id: ""}
      primitives:
        - {type: SPHERE, dimensions: [0.1]}
      primitive_poses:
        - position: {x: 0.0, y: 1.0, z: 2.0}
    - id: stale
      header: {frame_id: world}
      primitives:
        - {type: 2, dimensions: [0.05]}
    - id: stale
      operation: 1
    - id: pole
      header: {frame_id: tray}
      primitives:
        - {type: 3, dimensions: [1.0, 0.03]}
is_diff: false
