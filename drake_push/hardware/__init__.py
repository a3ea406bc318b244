"""The same controller against real robots over LCM (``drake-push run --hardware``) and
the fake hardware that stands in for them (``drake-push fake-hardware``).

One module, one job:

- :mod:`~drake_push.hardware.messages`: the LCM message types (``lcmtypes/*.lcm``,
  generated into ``drake_push_lcm``) and their conversions;
- :mod:`~drake_push.hardware.clock`: the time stamps on the wire (the wall clock, or
  the simulator's in tests);
- :mod:`~drake_push.hardware.interface`: the systems between LCM messages and the
  controller's vectors (poses in, commands out; and the fake hardware's reverse);
- :mod:`~drake_push.hardware.velocity`: the robots' velocities from their frames' stamps;
- :mod:`~drake_push.hardware.watchdog`: stale poses stop every robot;
- :mod:`~drake_push.hardware.station`: the hardware side of
  :func:`drake_push.diagram.build_diagram`'s station seam;
- :mod:`~drake_push.hardware.wire`: message arrivals counted and timed (lost, late);
- :mod:`~drake_push.hardware.fake`: the ``MultibodyPlant`` as a separate process on
  the same channels;
- :mod:`~drake_push.hardware.run`: the run against the wall clock, its phases, the
  stop on every exit path, the logs and metrics.
"""
