"""The live view: a WebSocket client on 127.0.0.1 sees the recorder's channels and their messages."""

import asyncio
import json
import threading

import pytest

pytest.importorskip("foxglove", reason="the live view needs the live extra (pip install 'hybridtrack[live]')")
websockets = pytest.importorskip("websockets", reason="the test's WebSocket client")

from hybridtrack.bags.live import LiveSink  # noqa: E402
from hybridtrack.bags.messages import TOPICS  # noqa: E402
from hybridtrack.bags.recorder import MessageRecorder  # noqa: E402
from hybridtrack.sim import Simulator  # noqa: E402


def test_a_client_sees_the_advertised_channels_and_receives_the_drive():
    import foxglove

    server = foxglove.start_server(host="127.0.0.1", port=0)  # any free port
    sink = LiveSink(rate=None, server=server)  # as fast as it runs
    drive = threading.Thread(target=lambda: Simulator("straight", "pp-gps", 0, taps=[MessageRecorder([sink])]).run())

    async def watch():
        async with websockets.connect(f"ws://127.0.0.1:{server.port}", subprotocols=["foxglove.sdk.v1"]) as ws:
            assert json.loads(await ws.recv())["op"] == "serverInfo"
            drive.start()
            topics, received, gone, next_id = {}, {}, set(), 0
            while True:
                try:
                    message = await asyncio.wait_for(ws.recv(), 5.0)
                except (TimeoutError, websockets.ConnectionClosed):
                    return topics, received
                if isinstance(message, str):
                    op = json.loads(message)
                    if op["op"] == "advertise":
                        subs = []
                        for ch in op["channels"]:
                            topics[ch["id"]] = (ch["topic"], ch["encoding"], ch["schemaName"])
                            subs.append({"id": next_id, "channelId": ch["id"]})
                            next_id += 1
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                    elif op["op"] == "unadvertise":  # the drive is over when every channel has gone
                        gone |= set(op["channelIds"])
                        if gone >= set(topics):
                            return topics, received
                elif message[0] == 1:  # message data: opcode, subscription id, log time, payload
                    sub = int.from_bytes(message[1:5], "little")
                    received[sub] = received.get(sub, 0) + 1

    try:
        topics, received = asyncio.run(watch())
    finally:
        drive.join()
        server.stop()
    advertised = {topic: (enc, schema) for topic, enc, schema in topics.values()}
    assert advertised[TOPICS.wheel] == ("cdr", "geometry_msgs/msg/TwistStamped")
    assert advertised[TOPICS.nmea] == ("cdr", "nmea_msgs/msg/Sentence")
    assert {TOPICS.imu, TOPICS.tf, TOPICS.commands, TOPICS.map} <= set(advertised)
    assert sum(received.values()) > 1000  # 15 s of a drive at 100 Hz and more
