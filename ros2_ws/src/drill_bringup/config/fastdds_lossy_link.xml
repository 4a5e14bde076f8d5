<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for a control link that loses packets (docs/reliability.md, lossy link).

  A reliable DDS stream repairs a lost sample when the reader learns it is missing: from the
  next sample, or from the writer's periodic heartbeat (Fast DDS default: every 3 s). In a
  lockstep exchange there is no next sample until the answer arrives, and in a realtime run a
  missing sample holds back the ones after it (in-order delivery), so with the default one lost
  packet costs up to 3 s. A 20 ms heartbeat (two control periods at 100 Hz) bounds that.
  Heartbeats are sent only while a sample is unacknowledged, so a healthy link pays nothing.
  Use: FASTDDS_DEFAULT_PROFILES_FILE=<this file> for every process of the graph.
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <data_writer profile_name="drill_lossy_link_writer" is_default_profile="true">
      <times>
        <heartbeat_period><sec>0</sec><nanosec>20000000</nanosec></heartbeat_period>
        <nack_response_delay><sec>0</sec><nanosec>0</nanosec></nack_response_delay>
      </times>
    </data_writer>
    <data_reader profile_name="drill_lossy_link_reader" is_default_profile="true">
      <times>
        <heartbeat_response_delay><sec>0</sec><nanosec>0</nanosec></heartbeat_response_delay>
      </times>
    </data_reader>
  </profiles>
</dds>
