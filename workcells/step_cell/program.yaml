# Pick a part from tray_pick and place it into tray_place (both pockets).
name: tray_to_tray
points:
  above_pick:  {xyz: [0.70, -0.35, 0.75]}   # TCP in the world (m)
  in_pick:     {xyz: [0.70, -0.35, 0.48]}   # inside the pocket (floor at 0.43)
  above_place: {xyz: [0.70, 0.35, 0.75]}
  in_place:    {xyz: [0.70, 0.35, 0.48]}
instructions:
  - home: true
  - movej: above_pick
    speed: 0.8
  - movel: in_pick
    speed: 0.3
  - wait: 0.3            # s: close the gripper
  - movel: above_pick
    speed: 0.3
  - movej: above_place
  - movel: in_place
    speed: 0.3
  - wait: 0.3            # s: open the gripper
  - movel: above_place
    speed: 0.3
  - home: true
