"""Service events reach a recorder that matches late (service_events.EVENT_QOS).

The analyser answers three calls before any recorder runs; a recorder started afterwards
records the analyser's event topic and, subscribing transient local as rosbag2 does when every
publisher offers it, gets those calls' request and reply events from the publisher's history.
Before, a recorder that matched the event publisher after a call (right after ``gravbal up``
said running:) missed that call's events."""
from gravbal_analysis.bag.reader import bag_summary, read_bag
from gravbal_msgs.srv import EvaluatePosture
from rclpy.serialization import deserialize_message
from waiting import stop, wait_count

NS = '/late'
EVENTS = f'{NS}/evaluate_posture/_service_event'


def test_calls_before_the_recorder_are_in_the_bag(processes, caller, ros_node, tmp_path):
    analyser = processes('gravbal_analysis', 'analyser', ns=NS,
                         params={'robots': "['puma560']"})
    assert caller.wait(EvaluatePosture, f'{NS}/evaluate_posture')
    for k in range(3):
        r = caller.call(EvaluatePosture, f'{NS}/evaluate_posture', robot='puma560',
                        mechanism='counterweight', position=[0.1 * k, -0.5, 3.0])
        assert r.success, r.message
    recorder = processes('gravbal_analysis', 'recorder', params={
        'output_dir': str(tmp_path), 'bag_name': 'late', 'topics': f"['{NS}/unused']",
        'services': f"['{NS}/evaluate_posture']", 'discover_gravbal': 'false'})
    bag = tmp_path / 'late'
    wait_count(lambda: sum(1 for _ in read_bag(bag)) if any(bag.glob('*.mcap')) else 0, 6,
               poll_s=1.0, what='the six events in the bag')   # completed chunks: every second
    assert stop(recorder) == 0
    stop(analyser)
    counts = {t: n for t, (_, n) in bag_summary(tmp_path / 'late').items()}
    assert counts[EVENTS] == 6          # (other topics: what else the session still runs)
    events = [deserialize_message(m.data, EvaluatePosture.Event)
              for m in read_bag(tmp_path / 'late')]
    requests = [e.request[0].position[0] for e in events if e.info.event_type == 1]
    assert requests == [0.0, 0.1, 0.2]                  # in the order they were made
    assert sum(e.info.event_type == 2 for e in events) == 3
