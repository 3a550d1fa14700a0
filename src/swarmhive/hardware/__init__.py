"""swarmhive.hardware: the lab behind the same Backend interface as the simulator.

- `swarm_file.load_swarm_file(path)` -> `SwarmFile` (crazyflies.yaml style, with `safety:`)
- `cflib_backend.CflibBackend(swarm, poses, detections, limits)`: `prepare()`, `takeoff()`,
  `now()`, `advance()`, `send()`, `interrupt()`, `close()`; raises `SafetyStop` once all are down
- `mocap.MotionCaptureSource(kind, options, body_names)` / `.from_spec("vicon:HOST", names)`
- `camera_node.CameraNode`, `opencv_frames`, `picamera2_frames` (frames stamped by
  `picamera2_capture_time`, `v4l2_capture_time`), `DetectionReceiver`
- `camera_calibration.run_calibration(...)`: `swarmhive camera calibrate`, views -> camera file
- `safety.SafetyLimits`, `safety.SafetyMonitor` (pure), `dry_run.dry_run(backend)`
- `cli.fly_hardware(...)`, `cli.run_hardware_trial(backend, scenario, method, out)`
"""
