"""drill_plant.hot_path and the loop of node_main.spin: the step's subscription waited on alone,
everything else still served."""
import threading
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Int64

from drill_plant.hot_path import HotSubscription, PacedSteps
from drill_plant.node_main import spin

QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def _node(ctx, name):
    return rclpy.create_node(name, context=ctx, start_parameter_services=False)


def test_a_wait_times_out_empty_then_hands_a_message_to_the_callback(context):
    node, sender = _node(context, "hot"), _node(context, "sender")
    got = []
    sub = node.create_subscription(Int64, "/hot_test/a", lambda m: got.append(m.data), QOS)
    hot = HotSubscription(sub, context)
    try:
        assert hot.wait(0.01) is False and got == []
        sender.create_publisher(Int64, "/hot_test/a", QOS).publish(Int64(data=7))
        # transient local: the message reaches the reader once matched, however late
        assert any(hot.wait(0.5) for _ in range(40))
        assert got == [7]
    finally:
        hot.close()
        node.destroy_node()
        sender.destroy_node()


def test_a_callback_with_message_info_gets_it(context):
    node, sender = _node(context, "hot_info"), _node(context, "sender_info")
    got = []
    sub = node.create_subscription(Int64, "/hot_test/b", lambda m, info: got.append((m, info)),
                                   QOS, raw=True)
    hot = HotSubscription(sub, context)
    try:
        sender.create_publisher(Int64, "/hot_test/b", QOS).publish(Int64(data=3))
        assert any(hot.wait(0.5) for _ in range(40))
        data, info = got[0]
        assert isinstance(data, bytes) and "publisher_gid" in info
    finally:
        hot.close()
        node.destroy_node()
        sender.destroy_node()


def test_a_flooded_hot_subscription_does_not_starve_the_nodes_timer(context):
    """The node's loop serves its timer while its hot subscription never runs dry."""
    node, sender = _node(context, "flooded"), _node(context, "flooder")
    taken, ticks = [], []
    sub = node.create_subscription(Int64, "/hot_test/flood", lambda m: taken.append(m.data), QOS)
    node.hot_path = HotSubscription(sub, context)
    node.create_timer(0.02, lambda: ticks.append(1))
    pub = sender.create_publisher(Int64, "/hot_test/flood", QOS)
    stop = threading.Event()

    def flood():
        k = 0
        while not stop.is_set():
            pub.publish(Int64(data=k))
            k += 1
    thread = threading.Thread(target=flood)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    thread.start()
    try:
        # done once the timer fired 10 times and the hot path took messages in between (or the
        # deadline: a starved timer fails below)
        deadline = time.monotonic() + 30.0
        spin(executor, node, lambda n: len(ticks) >= 10 and len(taken) >= 100
             or time.monotonic() > deadline)
    finally:
        stop.set()
        thread.join()
        node.hot_path.close()
        executor.shutdown()
        node.destroy_node()
        sender.destroy_node()
    assert len(ticks) >= 10 and len(taken) >= 100


def test_paced_steps_are_taken_at_their_due_time_and_not_before():
    due = time.monotonic() + 0.05
    taken = []
    paced = PacedSteps(lambda: due, lambda: taken.append(time.monotonic()), lambda: True,
                       wall_period=0.01)
    assert paced.wait(0.001) is False and taken == []  # not due within the timeout
    assert paced.wait(1.0) is True
    assert taken and taken[0] >= due
    # a step already due is taken at once (an overrun: the pacer decides what it is)
    due = time.monotonic() - 0.1
    assert paced.wait(0.0) is True and len(taken) == 2


def test_the_executor_may_wait_until_shortly_before_the_next_step():
    now = 100.0
    paced = PacedSteps(lambda: now + 0.01, lambda: None, lambda: True, wall_period=0.01)
    assert paced.spin_timeout(now) == pytest.approx(0.008)  # 2 ms before
    fast = PacedSteps(lambda: now + 0.001, lambda: None, lambda: True, wall_period=0.001)
    assert fast.spin_timeout(now) == pytest.approx(0.0005)  # half a period before
    assert fast.spin_timeout(now + 0.01) == 0.0  # late: no wait
    idle = PacedSteps(lambda: now + 5.0, lambda: None, lambda: True, wall_period=10.0)
    assert idle.spin_timeout(now) == 0.1


def test_while_the_hot_subscription_is_awaited_the_executor_never_waits(context):
    """The loop's executor spins serve what is ready and return: the awaited message is taken by
    the hot path, not through the executor's wait and dispatch."""
    node = _node(context, "awaiting")
    sub = node.create_subscription(Int64, "/hot_test/awaited", lambda m: None, QOS)
    node.hot_path = HotSubscription(sub, context)
    ticks, timeouts = [], []
    node.create_timer(0.01, lambda: ticks.append(1))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spin_once = executor.spin_once

    def recorded(timeout_sec=None):
        timeouts.append(timeout_sec)
        spin_once(timeout_sec=timeout_sec)
    executor.spin_once = recorded
    try:
        deadline = time.monotonic() + 30.0
        spin(executor, node, lambda n: len(ticks) >= 5 or time.monotonic() > deadline)
    finally:
        node.hot_path.close()
        executor.shutdown()
        node.destroy_node()
    assert len(ticks) >= 5  # the timer is still served
    assert timeouts and set(timeouts) == {0.0}
