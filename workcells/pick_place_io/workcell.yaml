# Pick and place with I/O on a library arm: the ABB IRB 120 of
# crobots_drake.robot.library (`robot: {model: abb_irb120}`; joint values in
# ABB's convention). The program mounts the gripper (`tool: gripper`), waits
# for the part sensor, closes the gripper valve, picks the part up
# (`payload: part`: its mass and inertia load the arm, its box is checked
# against the cell like the tool), carries it over, opens the valve and drops
# it (`payload: none`).
#
# The part rests on a table at pick and at place: its box touches the table
# top there by construction, so those pairs are allowed_collisions (the part
# against the pick/place tables). The gripper holds the part: Drake never
# checks a payload against the tool (both welded to the flange).
name: pick_place_io
description: ABB IRB 120 (library model) picking a 1 kg part with a gripper, I/O and waits.
robot:
  model: abb_irb120
  X_WB: {translation: [0, 0, 0]}
  mounted_on: [floor]
tools:
  gripper:                           # on the flange; TCP between the fingers
    p_WristTcp: [0, 0, 0.10]         # m
    mass: 0.6                        # kg
    p_com: [0, 0, 0.045]             # m, flange frame
    inertia: [0.0008, 0.0008, 0.0004, 0, 0, 0]   # kg·m² about the CoM
    radius: 0.025                    # m
payloads:
  part:
    mass: 1.0                        # kg
    p_com: [0, 0, 0.02]              # m, TCP frame (the box's centre)
    inertia: [0.00033, 0.00033, 0.00042, 0, 0, 0]  # kg·m²: a 50x50x40 mm box
    box: {size: [0.05, 0.05, 0.04]}  # m
    X_TcpP: {translation: [0, 0, 0.02]}   # the box from the TCP to 40 mm beyond it
outputs:
  gripper_close: {number: 1}
inputs:
  part_present: {number: 2}
allowed_collisions:
  - [part, pick_table]
  - [part, place_table]
obstacles:
  - name: floor
    box: {size: [1.5, 1.5, 0.02]}
    X_WO: {translation: [0, 0, -0.011]}
    color: [0.8, 0.8, 0.8, 1]
  - name: pick_table                 # top at z = 0.15 m
    box: {size: [0.20, 0.20, 0.15]}
    X_WO: {translation: [0.32, -0.25, 0.075]}
    color: [0.4, 0.4, 0.45, 1]
  - name: place_table                # top at z = 0.15 m
    box: {size: [0.20, 0.20, 0.15]}
    X_WO: {translation: [0.32, 0.25, 0.075]}
    color: [0.4, 0.4, 0.45, 1]
home: {j1_deg: 0, j2_deg: 0, j3_deg: 0, j4_deg: 0, j5_deg: 30, j6_deg: 0}
# The verified program as an ABB RAPID module (tooldata, loaddata,
# robtargets, MoveL/MoveJ/MoveAbsJ, SetDO, WaitDI \MaxTime, GripLoad).
exports: [csv, rapid]
