"""agb_common: what every agb package shares.

* :mod:`agb_common.params` — parameter files (YAML with provenance comments),
  ``KEY=VALUE`` overrides, one-line :class:`~agb_common.params.ParamError`;
  each package registers its own ``config/`` folder (entry point group
  ``agb.config``);
* :mod:`agb_common.discretize` — exact zero-order and polynomial-hold
  discretisation of the sampled models;
* :mod:`agb_common.qos` — the QoS profiles of every agb topic (needs rclpy);
* :mod:`agb_common.ros_common` — node helpers: typed ROS parameters,
  ``run_node``, executors, stamps (needs rclpy);
* :mod:`agb_common.loop_link` — the loop's start-up handshake, pairing and
  guarded services (needs rclpy and agb_msgs);
* :mod:`agb_common.loop_auth` — the per-run loop key and the MACs of the loop's
  messages (pure Python);
* :mod:`agb_common.diagnostics` — counters and states to OK/WARN/ERROR on
  ``/diagnostics`` (diagnostic_msgs imported when publishing).

params, discretize, loop_auth and diagnostics' assessment are pure
Python/numpy/scipy; the cores import only those.
"""
