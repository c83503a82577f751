# nav_msgs/msg/Path in ENU (REP-103/105), body FLU; stamps are plan time (s from the plan's start)
header:
  stamp:
    sec: 0
    nanosec: 0
  frame_id: "map"
poses:
  - header:
      stamp:
        sec: 0
        nanosec: 0
      frame_id: "map"
    pose:
      position:
        x: 200.0
        y: 100.0
        z: -10.0
      orientation:
        x: -0.012020236
        y: 0.012020236
        z: 0.707004607
        w: 0.707004607
  - header:
      stamp:
        sec: 1
        nanosec: 0
      frame_id: "map"
    pose:
      position:
        x: 200.0
        y: 101.5
        z: -10.075
      orientation:
        x: -0.012020236
        y: 0.012020236
        z: 0.707004607
        w: 0.707004607
  - header:
      stamp:
        sec: 5
        nanosec: 0
      frame_id: "map"
    pose:
      position:
        x: 200.0
        y: 107.5
        z: -10.375
      orientation:
        x: -0.012020236
        y: 0.012020236
        z: 0.707004607
        w: 0.707004607
  - header:
      stamp:
        sec: 10
        nanosec: 0
      frame_id: "map"
    pose:
      position:
        x: 200.0
        y: 115.0
        z: -10.75
      orientation:
        x: -0.012020236
        y: 0.012020236
        z: 0.707004607
        w: 0.707004607
  - header:
      stamp:
        sec: 15
        nanosec: 0
      frame_id: "map"
    pose:
      position:
        x: 200.0
        y: 122.5
        z: -11.125
      orientation:
        x: -0.012020236
        y: 0.012020236
        z: 0.707004607
        w: 0.707004607
  - header:
      stamp:
        sec: 20
        nanosec: 0
      frame_id: "map"
    pose:
      position:
        x: 200.0
        y: 130.0
        z: -11.5
      orientation:
        x: -0.012020236
        y: 0.012020236
        z: 0.707004607
        w: 0.707004607
  - header:
      stamp:
        sec: 25
        nanosec: 0
      frame_id: "map"
    pose:
      position:
        x: 200.903
        y: 137.427
        z: -11.875
      orientation:
        x: -0.002609947
        y: 0.019547358
        z: 0.616357261
        w: 0.787219674
  - header:
      stamp:
        sec: 30
        nanosec: 0
      frame_id: "map"
    pose:
      position:
        x: 203.559
        y: 144.421
        z: -12.25
      orientation:
        x: -0.000232032
        y: 0.019719462
        z: 0.516856792
        w: 0.855844697
  - header:
      stamp:
        sec: 35
        nanosec: 0
      frame_id: "map"
    pose:
      position:
        x: 207.813
        y: 150.576
        z: -12.625
      orientation:
        x: 0.002149264
        y: 0.019603359
        z: 0.409802698
        w: 0.911960985
  - header:
      stamp:
        sec: 40
        nanosec: 0
      frame_id: "map"
    pose:
      position:
        x: 213.418
        y: 155.532
        z: -13.0
      orientation:
        x: 0.004499157
        y: 0.019200745
        z: 0.296758738
        w: 0.954748836
  - header:
      stamp:
        sec: 45
        nanosec: 0
      frame_id: "map"
    pose:
      position:
        x: 220.047
        y: 159.001
        z: -13.375
      orientation:
        x: 0.006783285
        y: 0.018517507
        z: 0.179378015
        w: 0.983582542
  - header:
      stamp:
        sec: 50
        nanosec: 0
      frame_id: "map"
    pose:
      position:
        x: 227.314
        y: 160.78
        z: -13.75
      orientation:
        x: 0.008968281
        y: 0.017563626
        z: 0.059375129
        w: 0.998040922
  - header:
      stamp:
        sec: 55
        nanosec: 0
      frame_id: "map"
    pose:
      position:
        x: 234.805
        y: 161.0
        z: -14.125
      orientation:
        x: -0.000000003
        y: 0.016999181
        z: 0.000000163
        w: 0.999855503
  - header:
      stamp:
        sec: 60
        nanosec: 0
      frame_id: "map"
    pose:
      position:
        x: 242.305
        y: 161.0
        z: -14.5
      orientation:
        x: -0.000000003
        y: 0.016999181
        z: 0.000000163
        w: 0.999855503
