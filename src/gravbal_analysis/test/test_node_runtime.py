"""The Fast DDS service profile the nodes load before rclpy.init
(nodes.runtime.use_service_profile)."""
import xml.etree.ElementTree as ET

from gravbal_analysis.nodes.runtime import use_service_profile

NS = {'d': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def test_profile_is_set_and_raises_the_response_wait_to_one_second():
    env = {}
    path = use_service_profile(env)
    assert env == {'FASTRTPS_DEFAULT_PROFILES_FILE': path}
    root = ET.parse(path).getroot()
    (pub,) = root.findall('d:profiles/d:publisher', NS)
    assert pub.get('profile_name') == 'service'     # rmw_fastrtps's response-writer profile
    wait = pub.find('d:qos/d:reliability/d:max_blocking_time', NS)
    sec, nanosec = (float(wait.find(f'd:{k}', NS).text) for k in ('sec', 'nanosec'))
    assert sec + 1e-9 * nanosec == 1.0


def test_users_profile_file_and_other_middlewares_are_left_alone():
    for env in ({'FASTRTPS_DEFAULT_PROFILES_FILE': '/mine.xml'},
                {'FASTDDS_DEFAULT_PROFILES_FILE': '/mine.xml'},
                {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}):
        before = dict(env)
        assert use_service_profile(env) is None and env == before
    env = {'RMW_IMPLEMENTATION': 'rmw_fastrtps_dynamic_cpp'}
    assert use_service_profile(env) and 'FASTRTPS_DEFAULT_PROFILES_FILE' in env
