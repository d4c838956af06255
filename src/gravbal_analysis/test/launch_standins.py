"""Stand-ins of the launch API (ros2 launch is not on PyPI): the launch file is loaded over
them and the actions it would hand ros2 launch are recorded. Used by test_bringup_plan.py and
the workspace test test/test_launch.py."""
import importlib.util
import sys
import types
from pathlib import Path

LAUNCH_FILE = Path(__file__).resolve().parents[1] / 'launch' / 'gravbal.launch.py'


class Recorded:
    """A stand-in of a launch class: keeps its arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class FakeNode(Recorded):
    """launch_ros Node: what ``_shutdown_process`` is told (upstream: ExecuteLocal's)."""

    def _shutdown_process(self, context, *, send_sigint):
        return ('sigint' if send_sigint else 'timers only')


def load_launch_file(monkeypatch, path=LAUNCH_FILE):
    """The launch file as a module, over stand-ins of the launch modules it imports."""
    mods = {'launch': ['LaunchDescription'],
            'launch.actions': ['DeclareLaunchArgument', 'OpaqueFunction', 'RegisterEventHandler',
                               'Shutdown'],
            'launch.event_handlers': ['OnProcessExit', 'OnProcessStart'],
            'launch_ros': [], 'launch_ros.actions': []}
    for name, classes in mods.items():
        m = types.ModuleType(name)
        for c in classes:
            setattr(m, c, type(c, (Recorded,), {}))
        monkeypatch.setitem(sys.modules, name, m)
    sys.modules['launch_ros.actions'].Node = FakeNode
    spec = importlib.util.spec_from_file_location('gravbal_launch', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
