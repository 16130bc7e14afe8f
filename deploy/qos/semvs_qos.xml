<?xml version="1.0" encoding="UTF-8" ?>
<!--
  semvs QoS library, version 1. The classes of docs/topics.md as named
  profiles. Participant profiles choose transports and discovery; data
  writer/reader profiles (same name on both sides) choose the QoS class.
  Loaded by every semvs process (common/dds). Edit here, never in code.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <!-- UDP bound to the loopback interface only: nothing leaves the host. -->
      <transport_descriptor>
        <transport_id>semvs_udp_loopback</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <maxInitialPeersRange>40</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
      <!--
        Shared memory with segments well above a 4 MB frame (default 512 KiB
        loses 1 MB frames). The port health check waits 250 ms, not Fast
        DDS's 1 s: a sender that opens again the port of a killed peer waits
        that long for its dead listener, and with 1 s every peer of a killed
        service went silent for a second, which the health monitors' 1 s
        silent lease took for the loss of every service (docs/reliability.md).
      -->
      <transport_descriptor>
        <transport_id>semvs_shm</transport_id>
        <type>SHM</type>
        <segment_size>33554432</segment_size>
        <healthy_check_timeout_ms>250</healthy_check_timeout_ms>
        <maxInitialPeersRange>40</maxInitialPeersRange>
      </transport_descriptor>
      <!--
        Lab: UDP on all interfaces of a dedicated rig LAN, tuned for frames
        (docs/deploy.md, "Tuning semvs_lab", has the measured effect of each
        knob): socket buffers of 4 MiB (the kernel clamps them to
        net.core.{w,r}mem_max: raise those to 4 MiB on the rig machines),
        the largest UDP datagram (fewer datagrams and syscalls per frame; the
        kernel fragments them to the link MTU), blocking sends (a full send
        buffer waits instead of dropping a fragment that reliability would
        then have to repair). No flow controller (a throughput controller at
        GbE line rate multiplied p99 by 5). The link's MTU is the rig's: 9000
        (jumbo frames) cut p50 by a quarter and the sender's CPU by 30 %.
      -->
      <transport_descriptor>
        <transport_id>semvs_udp_lab</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <maxMessageSize>65500</maxMessageSize>
        <non_blocking_send>false</non_blocking_send>
      </transport_descriptor>
    </transport_descriptors>

    <!--
      Default for the local demo, tests, CI and benchmarks: UDP on 127.0.0.1.
      No SHM transport since 2026-12-15: Fast DDS 2.9's shared-memory ports
      did not survive the faults the services must survive. A restarted
      service that took a killed one's port number never heard from peers
      that had that port open; a peer sending to a hung (SIGSTOPped) service
      regenerated its port over and over, waiting out the port health check
      each time, until its own health went silent (fault bench, imaging hang:
      "required service 'servo' disappeared"). UDP on loopback has neither
      and costs little for commands, states and copied frames; frames on one
      host still go zero-copy (data sharing, semvs_zero_copy below) when
      SEMVS_FRAME_TRANSPORT / --frame-transport allow it. The transport
      benchmark's SHM rows keep their own profile (semvs_shm_only).
      The participant lease (10 s) is longer than a hang or a
      network partition the services recover from without a restart (the
      fault bench holds them 5 s): a participant dropped at its lease by one
      side only is not rediscovered by Fast DDS 2.9 (the side that kept it
      ignores the other's new acknowledgements), so the resumed service never
      heard from its peers again. Loss is detected by the health monitors'
      own 1 s silent lease (health.h), not by this lease.
    -->
    <participant profile_name="semvs_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>semvs_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <!-- Shared memory only (transport benchmark, SHM integration test). -->
    <participant profile_name="semvs_shm_only">
      <rtps>
        <userTransports>
          <transport_id>semvs_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- UDP on 127.0.0.1 only (transport benchmark, UDP integration test). -->
    <participant profile_name="semvs_udp_only">
      <rtps>
        <userTransports>
          <transport_id>semvs_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <!--
      Zero-copy frames on one host: the second, shared-memory-only participant
      that ZeroCopyFrameWriter and FrameInput (common/dds frame_transport.h)
      make beside the service's own. Only peers on this host can discover it,
      so the plain frame types never go onto a network.
    -->
    <participant profile_name="semvs_zero_copy">
      <rtps>
        <userTransports>
          <transport_id>semvs_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!--
      Lab across hosts or subnets: a discovery-server client. The server list
      comes from ROS_DISCOVERY_SERVER (e.g. "192.168.10.2:11811"), which Fast
      DDS reads at start; run the server with `fastdds discovery -i 0 -l IP -p 11811`.
    -->
    <participant profile_name="semvs_lab">
      <rtps>
        <userTransports>
          <transport_id>semvs_udp_lab</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <!-- QoS classes. Writer and reader profiles share names. -->
    <!-- image stream: best effort, keep last 2, volatile. -->
    <data_writer profile_name="image_stream">
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>2</depth></historyQos></topic>
    </data_writer>
    <data_reader profile_name="image_stream">
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>2</depth></historyQos></topic>
    </data_reader>

    <!--
      image reliable: frames that must not drop (step mode, servo loop).
      Repair timings for a lost fragment (docs/deploy.md, "Tuning
      semvs_lab"): the writer answers a NACK at once (default 5 ms) and
      heartbeats every 20 ms (default 3 s) so a reader that lost the tail of
      a frame learns of it within one frame period; the reader answers a
      heartbeat at once (default 5 ms). No flow controller: frames leave at
      line rate. Histories preallocated, grown on demand.
    -->
    <data_writer profile_name="image_reliable">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos></topic>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod>
        <nackResponseDelay><sec>0</sec><nanosec>0</nanosec></nackResponseDelay>
        <nackSupressionDuration><sec>0</sec><nanosec>0</nanosec></nackSupressionDuration>
      </times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="image_reliable">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos></topic>
      <times>
        <heartbeatResponseDelay><sec>0</sec><nanosec>0</nanosec></heartbeatResponseDelay>
      </times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!--
      image zero-copy: the plain frame types (FrameS/M/L) on one host, data
      sharing with loaned samples; reliable, keep last 4, transient local (a
      reader whose side of the data-sharing match completes after the first
      frames were written still gets them: volatile lost the first 2-3). The pool
      holds depth + 1 samples of the class; a reader that holds a sample
      longer than 4 newer frames sees it overwritten (FrameInput reports it).
    -->
    <data_writer profile_name="image_zero_copy">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos></topic>
    </data_writer>
    <data_reader profile_name="image_zero_copy">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos></topic>
    </data_reader>
    <!--
      The same frames, best effort: no acknowledgement between the processes
      (in-place p50 about half the reliable reader's, docs/topics.md), but
      frames written before the reader is attached to the writer's pool are
      lost. FrameInput uses it in auto mode, where the copying reader covers
      that start (frame_transport.h, ZeroCopyReliability).
    -->
    <data_reader profile_name="image_zero_copy_best_effort">
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos></topic>
    </data_reader>

    <!-- command / request / reply: reliable, keep last 10, volatile; stale commands expire. -->
    <data_writer profile_name="command">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <lifespan><duration><sec>10</sec></duration></lifespan>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>250000000</nanosec></announcement_period>
        </liveliness>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>10</depth></historyQos></topic>
    </data_writer>
    <!-- The reader keeps every request until it is taken (at most 256):
         with keep-last 10, a burst of more than 10 requests between two
         takes (a flooding or hostile client) pushed out the ones before it,
         a teach included (FuzzPeer.Positioning..., MalformedSamples.*).
         When it is full, reliable writers send again later. -->
    <data_reader profile_name="command">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness><kind>AUTOMATIC</kind><lease_duration><sec>1</sec></lease_duration></liveliness>
      </qos>
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>256</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>256</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
    </data_reader>

    <!--
      reply: reliable, keep last 10, transient local. A server may answer
      before its reply writer has matched a new client's reader (discovery is
      not symmetric in time); transient local hands such a reply over when the
      match completes. Clients keep only replies addressed to them.
    -->
    <data_writer profile_name="reply">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>10</depth></historyQos></topic>
    </data_writer>
    <data_reader profile_name="reply">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>10</depth></historyQos></topic>
    </data_reader>

    <!-- state / config / latest result: late joiners get the latest. -->
    <data_writer profile_name="state">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
    </data_writer>
    <data_reader profile_name="state">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
    </data_reader>

    <!-- health: like state, with liveliness on a short lease. -->
    <data_writer profile_name="health">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <!-- MANUAL_BY_TOPIC: asserted by the health samples themselves, which
             HealthPublisher writes again every lease / 4; HealthMonitor takes
             a bound writer silent for a lease as lost. Fast DDS 2.9's own
             liveliness change came only at the participant lease (3 s) with
             several participants (AUTOMATIC: eProsima/Fast-DDS#4373). The
             readers keep AUTOMATIC (the weakest request: any writer matches). -->
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>1</sec></lease_duration>
        </liveliness>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
    </data_writer>
    <data_reader profile_name="health">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec></lease_duration>
        </liveliness>
      </qos>
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
    </data_reader>
  </profiles>
</dds>
