"""segame_sim: the simulated facility and the fake devices, in three layers below the nodes.

- `world`: what is where at time t, without ROS or pixels: a site file's buildings (`site`), the drone,
  buildings and clutter as functions of time (`objects`), the drone's flight (`flight`) or a vehicle's
  telemetry (`vehicle_track`).
- `render`: pixels of the world: the pinhole camera (`pinhole`), one frame and its truth (`frame`), clips
  with known truth for scoring a detector offline (`clips`).
- `fakes`: devices on 127.0.0.1 that behave as the hardware does: the Reolink HTTP API (`reolink`), ONVIF
  (`onvif`), a camera's pan axis (`pan_model`), its video over HTTP-FLV and Snap (`video`) and RTSP (`rtsp`),
  fault injection (`faults`), a MAVLink autopilot (`vehicle`), a Crazyflie over CRTP (`crazyflie`).
- `plan_cameras`: each directional camera of a plan as a whole fake RLC-823A rendering the one world.
- Nodes: `sim_node` (the `sim` executable), `interface_echo_node`; the fakes' own executables are their
  modules' `main`.
"""
