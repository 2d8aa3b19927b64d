# STEP cell: the demo's revolute arm picking from one tray and placing into
# another, the fixtures coming from one STEP assembly (cell_mm.step, drawn in
# mm in the world frame; written by scripts/make_example_step.py). Each solid
# of the assembly is a body "cell/<part>" with its own name and colour.
# Units: m, kg; angles say their unit.
name: step_cell
description: Revolute arm pick-and-place between two trays of a STEP assembly (mm).
robot:
  spec:
    configuration: revolute
    dimensions: {base_height: 0.5, link1: 0.5, link2: 0.45}   # G, H, E (m)
    payload: 1.0          # kg, point mass at the wrist
  X_WB: {translation: [0, 0, 0]}
  tool: {p_WristTcp: [0, 0, 0.10], mass: 0.2}   # a 10 cm gripper along link 2
  mounted_on: [floor]
obstacles:
  - name: floor
    box: {size: [3.0, 3.0, 0.02]}
    X_WO: {translation: [0, 0, -0.011]}
    color: [0.8, 0.8, 0.8, 1]
  - name: cell            # table, tray_pick, tray_place, fence, post
    mesh:
      file: cell_mm.step  # its unit (mm) is read from the file
      tolerance_mm: 0.5   # tessellation: within 0.5 mm of the true surface
      exclude: [post]     # a guard post outside the robot's reach, left out
home: {base_deg: 0, shoulder_deg: 0, elbow_deg: 90}
positions:
  ready: {base_deg: 0, shoulder_deg: 20, elbow_deg: 80}
exports: [csv, rapid]
