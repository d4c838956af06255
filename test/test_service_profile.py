"""gravbal's nodes wait for a client's response reader to be matched before they give an answer up
(config/fastdds_services.xml, loaded by node_runtime.run_node).

Client A's response reader asks for transient-local durability, which a service's volatile
response writer can never serve: A's request arrives, its answer cannot be delivered, and the
single-threaded node sits in send_response for the profile's max_blocking_time before it drops
it. Client B asks right after A, so B's answer comes after that wait: at least the profile's 1 s
(Fast DDS's default would release it after 0.1 s). This is the wait that saves an answer to a
client whose response reader is matched late, as happens when a client calls a node that has just
started on a busy machine.
"""
import time

from rclpy.qos import DurabilityPolicy, QoSProfile
from std_srvs.srv import Trigger


def test_node_waits_for_an_unmatched_response_reader(processes, caller, ros_node):
    # A is created before B: our participant announces A's endpoints before B's, on the in-order
    # reliable discovery streams, so once B's call has gone through the node knows A's request
    # writer too and A's request will arrive (A itself is never "ready": its reader never matches)
    a = ros_node.create_client(Trigger, '/profile/sim/stop', qos_profile=QoSProfile(
        depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    try:
        processes('gravbal_sim', 'sim', ns='/profile', params={'autostart': 'false'})
        assert caller.wait(Trigger, '/profile/sim/stop')
        assert caller.call(Trigger, '/profile/sim/stop').success        # B's path works
        start = time.monotonic()
        fa = a.call_async(Trigger.Request())
        reply = caller.call(Trigger, '/profile/sim/stop')
        waited = time.monotonic() - start
        assert reply.success and reply.message.startswith('not running')
        assert not fa.done()                      # A's answer could not be delivered
        assert waited >= 1.0, f'B answered after {waited:.3f} s: the node did not wait for A'
    finally:
        ros_node.destroy_client(a)
