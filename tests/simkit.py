"""A scripted controller and a running simulator, for the node and graph tests."""
from __future__ import annotations

import roskit


class ScriptedController:
    """Answers each new ShipState with `rudder_of(step)` under one or more source names, and a
    re-offered one with the same commands again."""

    def __init__(self, node, rudder_of, sources=('pd',), answer_until=10**9, finished_at=None,
                 status_late=()):
        from kcs_interfaces.msg import GuidanceStatus, RudderCommand, ShipState
        from kcs_common.messages import STATUS_TOPIC_OF, TOPIC_RUDDER, TOPIC_STATE
        from kcs_common.node_utils import QOS_HISTORY, QOS_STREAM

        self.RudderCommand = RudderCommand
        self.node = node
        self.rudder_of = rudder_of
        self.sources = sources
        self.answer_until = answer_until
        self.states = []
        self.received = 0          # every message, re-offers included
        self._answered = []        # the commands that answered the latest state
        self.pub = node.create_publisher(RudderCommand, TOPIC_RUDDER, QOS_HISTORY)
        # finished_at {source: step}: each new state gets that source's GuidanceStatus, finished
        # from that step on (as ILOS and the agent publish theirs, before the command); for the
        # sources in status_late, only once the next state came (a status that arrived late).
        self.finished_at = finished_at or {}
        self.status_late, self._late = status_late, []
        self.GuidanceStatus = GuidanceStatus
        self.status_pubs = {source: node.create_publisher(GuidanceStatus, STATUS_TOPIC_OF[source],
                                                          QOS_HISTORY)
                            for source in self.finished_at}
        node.create_subscription(ShipState, TOPIC_STATE, self._on_state, QOS_STREAM)

    def _on_state(self, msg):
        self.received += 1
        if self.states and msg.step == self.states[-1].step:
            # A re-offer: the simulator holds step 0 and offers it again until it has an answer.
            # Ours may have been published before the simulator's side of the match completed,
            # and lost (its command subscription is volatile): answer again, the same commands,
            # as the PD and DDPG nodes do. Not answering re-offers left the simulator waiting
            # for ever, on a loaded machine, in three of these tests.
            for command in self._answered:
                self.pub.publish(command)
            return
        self.states.append(msg)
        self._answered = []
        if msg.step >= self.answer_until:
            return
        for pub, status in self._late:
            pub.publish(status)
        self._late = []
        for source, pub in self.status_pubs.items():
            status = self.GuidanceStatus(header=msg.header, step=msg.step,
                                         finished=msg.step >= self.finished_at[source])
            if source in self.status_late:
                self._late.append((pub, status))
            else:
                pub.publish(status)
        for source in self.sources:
            value = self.rudder_of(msg.step) if callable(self.rudder_of) \
                else self.rudder_of[source](msg.step)
            self._answered.append(self.RudderCommand(header=msg.header, rudder_angle_rad=value,
                                                     source=source, step=msg.step))
            self.pub.publish(self._answered[-1])

    def wait_steps(self, executor, n, timeout_s=30.0):
        return roskit.wait_until(lambda: len(self.states) > n and self.states[-1].step >= n,
                                 timeout_s, executor=executor)

    def report(self) -> str:
        """What this controller saw and what its node sees of the graph (a failure's message)."""
        from kcs_common.messages import TOPIC_RUDDER, TOPIC_STATE, TOPIC_WIND

        last = self.states[-1].step if self.states else None
        return (f'controller: {len(self.states)} states (last step {last}), {self.received} '
                f'messages with re-offers; '
                + roskit.graph_view(self.node, (TOPIC_STATE, TOPIC_RUDDER, TOPIC_WIND)) + '\n')


def start_simulator(node_process, ros_node):
    """A real-time simulator at 20x, once its states flow (the test node sees three)."""
    from kcs_interfaces.msg import ShipState
    from kcs_common.messages import TOPIC_STATE
    from kcs_common.node_utils import QOS_STREAM

    states = roskit.Collector(ros_node, ShipState, TOPIC_STATE, QOS_STREAM)
    # speed_up given as an integer: accepted where a double is declared.
    sim = node_process('kcs_sim', 'simulator',
                       params={'mode': 'realtime', 'speed_up': 20, 'controller': 'pd'})
    assert roskit.wait_until(lambda: len(states) > 2, 60, executor=ros_node.executor_), \
        sim.output()
    return sim
