<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS reliability timing for a team whose hosts talk over a lossy network (scripts/run_hosts.py
     uses it; on real robots: export FASTRTPS_DEFAULT_PROFILES_FILE=config/fastdds_lossy_links.xml).

     A reliable reader delivers samples in order, so one lost datagram holds back every later sample of
     its topic until the writer resends it. The writer learns of the loss from the reader's answer to
     its next heartbeat; Fast DDS's default heartbeat period is 3 s, which would stall a lockstep tick
     for seconds (past the world's step timeout) on each loss. Heartbeats every 50 ms bound a repair to
     about that. A writer sends periodic heartbeats only while it has unacknowledged samples. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="social_foraging_lossy_links" is_default_profile="true">
      <times>
        <initialHeartbeatDelay><sec>0</sec><nanosec>5000000</nanosec></initialHeartbeatDelay>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
        <nackResponseDelay><sec>0</sec><nanosec>1000000</nanosec></nackResponseDelay>
      </times>
    </data_writer>
    <data_reader profile_name="social_foraging_lossy_links_reader" is_default_profile="true">
      <times>
        <heartbeatResponseDelay><sec>0</sec><nanosec>1000000</nanosec></heartbeatResponseDelay>
      </times>
    </data_reader>
  </profiles>
</dds>
