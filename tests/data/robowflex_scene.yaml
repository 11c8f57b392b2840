# A planning scene in robowflex's YAML dialect (as MotionBenchMaker writes its scene files):
# vectors as lists, no header when the frame is world, the planning frame repeated as an
# identity fixed frame, ACM rows as plain lists. One object mixes in the ROS mapping form.
name: "(noname)+"
robot_state:
  joint_state:
    name: [shoulder_pan_joint]
    position: [0.0]
robot_model_name: ur5
fixed_frame_transforms:
  - child_frame_id: world
    transform:
      translation: [0, 0, 0]
      rotation: [0, 0, 0, 1]
  - child_frame_id: shelf_frame
    transform:
      translation: [0.7, 0.0, 0.0]
      rotation: [0, 0, 0.7071067811865476, 0.7071067811865476]
allowed_collision_matrix:
  entry_names: [base_link, shoulder_link, Cube1]
  entry_values:
    - [false, true, false]
    - [true, false, true]
    - [false, true, false]
world:
  collision_objects:
    - id: Cube1
      pose:
        position: [0.8, 0, 0.52]
        orientation: [0, 0, 0, 1]
      primitives:
        - type: box
          dimensions: [0.07, 0.07, 0.07]
      primitive_poses:
        - position: [0, 0, 0]
          orientation: [0, 0, 0, 1]
    - header:
        frame_id: shelf_frame
      id: board
      pose:
        position: {x: 0.0, y: 0.0, z: 1.0}
        orientation: {x: 0.0, y: 0.0, z: 0.0, w: 1.0}
      type:
        key: ""
        db: ""
      primitives:
        - type: cylinder
          dimensions: [0.5, 0.02]
      primitive_poses:
        - position: [0.1, 0, 0]
          orientation: [0, 0, 0, 1]
    - id: gone
      primitives:
        - {type: sphere, dimensions: [1.0e-2]}
      primitive_poses:
        - {position: [5, 5, 5], orientation: [0, 0, 0, 1]}
    - id: gone
      operation: remove
