<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile that gravbal's nodes load when no profile file of the user's is set
  (gravbal_analysis.node_runtime.use_service_profile).

  A service's response writer waits up to reliability.max_blocking_time for the client's response
  reader to be matched before it gives up with "failed to send response (timeout): client will not
  receive response" (rmw_fastrtps >= 7.2, ros2/rmw_fastrtps#704; the default is 100 ms). A client
  that has just discovered a freshly started node can send its request before that node has
  discovered the client's response reader; on a loaded machine that takes longer than 100 ms and the
  answer is lost. One second covers it.

  The profile named "service" applies to the response writers of all services and to nothing else.
  If you set FASTRTPS_DEFAULT_PROFILES_FILE yourself, add this publisher profile to your file.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <publisher profile_name="service">
      <qos>
        <reliability>
          <max_blocking_time>
            <sec>1</sec>
            <nanosec>0</nanosec>
          </max_blocking_time>
        </reliability>
      </qos>
    </publisher>
  </profiles>
</dds>
