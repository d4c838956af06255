"""The player node: republishes a bag's messages (raw CDR) with their original timing.

Messages go out in the order they were recorded, spaced by their recorded reception times
divided by ``rate`` (or back to back with ``rate`` = 0: as fast as possible), from a thread of
their own so that timing does not depend on the executor.

The bag is read with the salvage reader (``load_messages``; the per-channel work, topic, type
and QoS, once per channel): a bag that was not closed (the recorder was killed or its disk
filled up) or that is damaged plays every message of its intact chunks, and the node logs what
it recovered and that ``gravbal bag reindex`` finalises the bag. A bag that cannot be
read at all (not MCAP, a FIFO, a directory that is no bag), an unknown topic or nothing to play
is a start-up error (exit code 2) with the reason.

Parameters: ``PARAMETERS`` below (declared through ``nodes.parameters``; the README's player
table is generated from them and a test keeps the two equal). All are read-only: a player
plays one bag with one configuration; start another to play it differently.

The node logs how many messages it played per topic.
"""
from __future__ import annotations

import sys
import threading
import time
from operator import attrgetter

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ..bag.reader import inspect_bag
from ..bag.salvage import bulk
from ..bag.schema import BagError
from .parameters import Param, Parameters
from .recorder_node import message_class
from .runtime import run_node

__all__ = ['PlayerNode', 'PARAMETERS', 'main', 'playback_schedule', 'load_messages']

PARAMETERS = (
    Param('bag', '', 'the bag to play: a bag directory or one .mcap file (required)',
          read_only=True, check=lambda v: None if v else 'is required (a bag directory or '
          '.mcap file)'),
    Param('topics', [], 'topics to play; [] = every topic except service events',
          type='string_array', read_only=True),
    Param('rate', 1.0, 'time factor: 2.0 plays twice as fast; 0 = as fast as possible',
          range=(0.0, 1000.0), read_only=True),
    Param('wait_for_subscribers', 0, 'before playing, wait until every played topic has this '
          'many subscribers', range=(0, 1000), read_only=True),
    Param('wait_timeout', 30.0, 'the longest wait for those subscribers before playing anyway',
          unit='s', range=(0.0, 3600.0), read_only=True),
    Param('qos_depth', 1000, 'keep-last depth of the publishers (reliable unless the bag says '
          'every recorded publisher was best effort)', range=(1, 10 ** 7), read_only=True),
    Param('exit_when_done', True, 'shut the node down once everything is played and '
          'acknowledged', read_only=True),
)


def playback_schedule(log_times, rate: float):
    """Seconds after the start at which each message is due (all 0 for rate 0)."""
    if rate < 0:
        raise ValueError(f'rate must be >= 0, got {rate}')
    if not log_times:
        return []
    t0 = log_times[0]
    return [0.0 if rate == 0 else (t - t0) * 1e-9 / rate for t in log_times]


def load_messages(bag: str, topics, rate: float):
    """(report, messages, schedule) of a bag: what the player reads before it publishes.

    ``report`` is ``bag.reader.inspect_bag``'s; the messages of ``topics`` (empty: every topic
    but the service events) in the order of their recorded reception (a stable sort by log
    time: a topic keeps its own order); their due times at ``rate``. ValueError (the player's
    start-up error) with the reason for a bag that cannot be read, a topic it does not hold or
    nothing to play. The per-channel work (topic, type, QoS) is done once per channel."""
    try:
        report = inspect_bag(bag)
    except (OSError, BagError) as exc:
        raise ValueError(f'cannot read bag {bag}: {exc}') from exc
    missing = set(topics) - set(report.topics)
    if missing:
        raise ValueError(f'topics not in the bag: {", ".join(sorted(missing))}')
    play = set(topics) or {t for t in report.topics if not t.endswith('/_service_event')}
    with bulk():
        messages = sorted(report.messages_of(play), key=attrgetter('log_time'))
    if not messages:
        raise ValueError(f'nothing to play: the bag {bag} holds no messages on '
                         + (', '.join(sorted(play)) or 'any topic'))
    return report, messages, playback_schedule([m.log_time for m in messages], rate)


class PlayerNode(Node):

    def __init__(self, **kwargs):
        super().__init__('player', **kwargs)
        self.params = Parameters(self, PARAMETERS)
        p = dict(self.params.values)
        rate = float(p['rate'])
        topics = [t for t in p['topics'] if t]
        report, self.messages, self.schedule = load_messages(p['bag'], topics, rate)
        for line in report.problems():
            self.get_logger().warning(line)
        if not report.closed:
            self.get_logger().warning(
                f'{p["bag"]} was not closed or is damaged: playing the {len(self.messages)} '
                f'messages of its intact chunks; `gravbal bag reindex {p["bag"]}` finalises it')
        self.pubs = {}
        for m in self.messages:
            if m.topic not in self.pubs:
                best_effort = m.qos and all(q.get('reliability') == 'best_effort' for q in m.qos)
                latched = m.qos and all(q.get('durability') == 'transient_local' for q in m.qos)
                qos = QoSProfile(
                    depth=int(p['qos_depth']),
                    reliability=(ReliabilityPolicy.BEST_EFFORT if best_effort
                                 else ReliabilityPolicy.RELIABLE),
                    durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                else DurabilityPolicy.VOLATILE))
                try:
                    cls = message_class(m.type)
                except (ImportError, AttributeError, ValueError) as exc:
                    raise ValueError(f'cannot play {m.topic}: type {m.type!r} is not '
                                     f'installed ({exc})') from exc
                self.pubs[m.topic] = self.create_publisher(cls, m.topic, qos)
        self.played = {t: 0 for t in self.pubs}
        self.opts = p
        self.get_logger().info(f'playing {len(self.messages)} messages of {p["bag"]} '
                               f'at rate {rate:g}'
                               + (' (as fast as possible)' if rate == 0 else ''))
        # playing starts once the executor spins the node (a timer's first call), so that the
        # end of a short playback cannot shut rclpy down before the executor exists
        self._spinning = threading.Event()
        self._start_timer = self.create_timer(0.01, self._on_spinning)
        self.thread = threading.Thread(target=self._play, daemon=True)
        self.thread.start()

    def _on_spinning(self):
        self._start_timer.cancel()
        self._spinning.set()

    def _wait_for_subscribers(self):
        n, deadline = int(self.opts['wait_for_subscribers']), time.monotonic() + float(
            self.opts['wait_timeout'])
        while n > 0 and time.monotonic() < deadline and rclpy.ok():
            if all(p.get_subscription_count() >= n for p in self.pubs.values()):
                return
            time.sleep(0.05)

    def _play(self):
        try:
            while not self._spinning.wait(0.1):
                if not rclpy.ok():
                    return
            self._wait_for_subscribers()
            start = time.monotonic()
            for m, due in zip(self.messages, self.schedule):
                delay = start + due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                if not rclpy.ok():
                    return
                self.pubs[m.topic].publish(m.data)
                self.played[m.topic] += 1
            for pub in self.pubs.values():
                pub.wait_for_all_acked(Duration(seconds=10))
            self.get_logger().info(f'done: {self.played}')
        except Exception as exc:  # noqa: BLE001 - shutdown while playing
            if rclpy.ok():
                self.get_logger().error(f'playback failed: {exc!r}')
        if self.opts['exit_when_done'] and rclpy.ok():
            rclpy.try_shutdown()


def main(args=None):
    return run_node(PlayerNode, args)


if __name__ == '__main__':
    sys.exit(main())
