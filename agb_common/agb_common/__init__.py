"""agb_common: what every agb package shares.

* :mod:`agb_common.params` — parameter files (YAML with provenance comments),
  ``KEY=VALUE`` overrides, one-line :class:`~agb_common.params.ParamError`;
  each package registers its own ``config/`` folder (entry point group
  ``agb.config``);
* :mod:`agb_common.discretize` — exact zero-order and polynomial-hold
  discretisation of the sampled models;
* :mod:`agb_common.qos` — the QoS profiles of every agb topic (needs rclpy);
* :mod:`agb_common.ros_common` — node helpers: typed ROS parameters,
  ``run_node``, executors, stamps (needs rclpy).

The first two are pure Python/numpy/scipy; the cores import only those.
"""
