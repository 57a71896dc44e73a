<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS resource limits of every agb reader and writer (issue 9: bursts).

  Fast DDS' default ResourceLimitsQos holds at most 5,000 samples per reader and
  writer, whatever the ROS history says: a KEEP_ALL reader (the loop's readers,
  ros_common.STREAM_SUB) that is not spinning (busy, descheduled) takes 5,000 of a
  burst and, within one process (intra-process delivery), never gets the rest
  (measured here: 5,000 of 10,000, nothing repaired after 60 s, nothing counted
  since the burst's end carries no later step). 10,000 samples = STREAM_DEPTH,
  the writers' keep-last depth (2 s of 5 kHz steps): a reader holds what a writer
  keeps. Loaded through FASTRTPS_DEFAULT_PROFILES_FILE by agb_common.dds_profile
  unless the user names a profile file of their own; ROS QoS (history, depth,
  reliability, durability) still comes from the code (RMW_FASTRTPS_USE_QOS_FROM_XML unset).

  Fast DDS' own log (errors, warnings) goes to stderr (StdoutErrConsumer), not to its
  default stdout: a shared-memory port left locked by a dead process, a bad
  ROS_DISCOVERY_SERVER, ... would otherwise print into the stdout of `agb ... --json`
  (tests/test_dds_profile.py).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
<profiles>
  <data_writer profile_name="agb_default_writer" is_default_profile="true">
    <topic>
      <resourceLimitsQos>
        <max_samples>10000</max_samples>
        <max_instances>1</max_instances>
        <max_samples_per_instance>10000</max_samples_per_instance>
        <allocated_samples>100</allocated_samples>
      </resourceLimitsQos>
    </topic>
  </data_writer>
  <data_reader profile_name="agb_default_reader" is_default_profile="true">
    <topic>
      <resourceLimitsQos>
        <max_samples>10000</max_samples>
        <max_instances>1</max_instances>
        <max_samples_per_instance>10000</max_samples_per_instance>
        <allocated_samples>100</allocated_samples>
      </resourceLimitsQos>
    </topic>
  </data_reader>
</profiles>
<log>
  <use_default>FALSE</use_default>
  <consumer>
    <class>StdoutErrConsumer</class>
    <property>
      <name>stderr_threshold</name>
      <value>Log::Kind::Warning</value>
    </property>
  </consumer>
</log>
</dds>
