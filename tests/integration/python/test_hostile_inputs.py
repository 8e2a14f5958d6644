"""Malformed and hostile requests against the real potamoi-server (the engine on a tiny
random-weight model exported by tools/reference/export.py), from Python.

Every request gets exactly one answer with a precise code and a message naming the field;
a burst far beyond the queue answers only OK or RESOURCE_EXHAUSTED; the daemon still
serves afterwards and exits 0 on SIGTERM.
"""
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import unittest

STUBS = os.environ.get("POTAMOI_PYTHON_STUBS", "")
SERVER = os.environ.get("POTAMOI_SERVER", "")
SOURCE = os.environ.get("POTAMOI_SOURCE_DIR", "")
sys.path.insert(0, STUBS)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import grpc  # noqa: E402

from potamoi_client import Client  # noqa: E402
from test_python_client import _wait_for_port  # noqa: E402

K = [50, 0, 32, 0, 50, 24, 0, 0, 1]  # for the 64 x 48 test frame
T = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
OK_POINT = [1.0, 0.5, 30.0, -1.0, 12.0]


@unittest.skipUnless(STUBS and SERVER and SOURCE,
                     "needs POTAMOI_PYTHON_STUBS, POTAMOI_SERVER and POTAMOI_SOURCE_DIR")
class HostileInputTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        from potamoi.v1 import grounding_pb2, grounding_pb2_grpc
        cls.pb = grounding_pb2
        cls.tmp = tempfile.TemporaryDirectory()
        model = os.path.join(cls.tmp.name, "tiny.safetensors")
        subprocess.run(["/usr/bin/python3", os.path.join(SOURCE, "tools/reference/export.py"),
                        "--config", "tiny", "--random-init", "--seed", "1", "--out", model],
                       check=True, capture_output=True)
        cls.log = os.path.join(cls.tmp.name, "daemon.log")
        with open(cls.log, "w") as log:
            cls.proc = subprocess.Popen(
                [SERVER, "--listen", "127.0.0.1:0", "--metrics-listen", "", "--model", model,
                 "--max-queue-size", "8", "--max-batch-size", "4", "--max-image-pixels", "4000000", "--threads-per-instance", "1"],
                stdout=log, stderr=subprocess.STDOUT)
        try:
            port = _wait_for_port(cls.log, "grpc")
        except AssertionError:
            cls.proc.kill()
            with open(cls.log) as f:
                raise AssertionError("the daemon did not start:\n" + f.read())
        cls.channel = grpc.insecure_channel(
            f"127.0.0.1:{port}", options=[("grpc.max_send_message_length", 64 << 20)])
        grpc.channel_ready_future(cls.channel).result(timeout=30)
        cls.stub = grounding_pb2_grpc.GroundingStub(cls.channel)
        cls.png = cls._png(64, 48)
        # Until the model is loaded and warmed up the daemon answers FAILED_PRECONDITION
        # (health NOT_SERVING); on a loaded machine that takes seconds, so wait on health.
        ready = Client(f"127.0.0.1:{port}")
        ready.wait_until_serving(timeout=120)
        ready.channel.close()

    @classmethod
    def tearDownClass(cls):
        cls.channel.close()
        cls.proc.send_signal(signal.SIGTERM)
        rc = cls.proc.wait(timeout=60)
        cls.tmp.cleanup()
        assert rc == 0, f"daemon exited with {rc}"

    @staticmethod
    def _png(w, h):
        import struct
        import zlib
        rows = b"".join(b"\0" + bytes(v for x in range(w) for v in (x * 4 % 256, y * 5 % 256, 128))
                        for y in range(h))

        def chunk(tag, data):
            return (struct.pack(">I", len(data)) + tag + data
                    + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))
        return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))

    def _request(self, prompt="the red boat", image=None, points=None, calib=None, options=None):
        pb = self.pb
        r = pb.GroundRequest(prompt=prompt)
        if image is None:
            r.image.encoded = self.png
        else:
            r.image.CopyFrom(image)
        if points is not None:
            r.radar.packed.extend(points)
        if calib is not None:
            r.calibration.intrinsics.extend(calib[0])
            r.calibration.radar_to_camera.extend(calib[1])
        if options is not None:
            r.options.CopyFrom(options)
        return r

    def _expect_invalid(self, request, fragment):
        with self.assertRaises(grpc.RpcError) as cm:
            self.stub.Ground(request, timeout=30)
        self.assertEqual(cm.exception.code(), grpc.StatusCode.INVALID_ARGUMENT, cm.exception.details())
        self.assertIn(fragment, cm.exception.details())

    def test_bad_images(self):
        pb = self.pb
        rng = random.Random(3)
        self._expect_invalid(pb.GroundRequest(prompt="boat"), "image")
        self._expect_invalid(self._request(image=pb.Image(encoded=self.png[:40])), "image")
        self._expect_invalid(self._request(image=pb.Image(encoded=bytes(rng.getrandbits(8) for _ in range(4096)))),
                             "image")
        raw = pb.RawImage
        self._expect_invalid(self._request(image=pb.Image(raw=raw(width=10, height=10, format=1, pixels=b"\0" * 7))),
                             "image.raw.pixels")
        self._expect_invalid(self._request(image=pb.Image(raw=raw(width=0, height=0, format=1))), "image.raw")
        self._expect_invalid(self._request(image=pb.Image(raw=raw(width=2, height=2, pixels=b"\0" * 12))),
                             "image.raw.format")
        self._expect_invalid(self._request(image=pb.Image(raw=raw(width=4294967295, height=4294967295, format=1,
                                                                  pixels=b"\0" * 12))), "side longer than 16384")
        self._expect_invalid(self._request(image=pb.Image(raw=raw(width=16000, height=16000, format=1,
                                                                  pixels=b"\0" * 12))), "exceeds the limit")

    def test_bad_prompts_and_options(self):
        pb = self.pb
        self._expect_invalid(self._request(prompt=""), "prompt")
        self._expect_invalid(self._request(prompt="boat " * 2000), "prompt")
        self._expect_invalid(self._request(options=pb.GroundOptions(score_threshold=5)), "score_threshold")
        self._expect_invalid(self._request(options=pb.GroundOptions(score_threshold=float("nan"))),
                             "score_threshold")
        self._expect_invalid(self._request(options=pb.GroundOptions(nms_iou_threshold=-1)), "nms_iou_threshold")

    def test_bad_radar_and_calibration(self):
        self._expect_invalid(self._request(points=OK_POINT), "calibration")
        self._expect_invalid(self._request(points=OK_POINT[:4], calib=(K, T)), "radar.packed")
        self._expect_invalid(self._request(points=OK_POINT, calib=([1, 2, 3], T)), "calibration.intrinsics")
        self._expect_invalid(self._request(points=OK_POINT, calib=([0] * 9, T)), "singular")
        self._expect_invalid(self._request(points=OK_POINT, calib=([float("nan")] * 9, T)), "not finite")

    def test_non_finite_points_are_dropped_and_counted(self):
        points = [float("nan")] * 5 + [float("inf")] * 5 + OK_POINT
        r = self.stub.Ground(self._request(points=points, calib=(K, T)), timeout=30)
        self.assertEqual(r.radar_points_dropped, 2)
        r = self.stub.Ground(self._request(points=OK_POINT * 50000, calib=(K, T)), timeout=60)
        self.assertEqual(r.radar_points_dropped, 0)

    def test_burst_beyond_the_queue_answers_ok_or_resource_exhausted(self):
        codes, lock = {}, threading.Lock()

        def one():
            try:
                self.stub.Ground(self._request(), timeout=60)
                code = "OK"
            except grpc.RpcError as e:
                code = e.code().name
            with lock:
                codes[code] = codes.get(code, 0) + 1

        threads = [threading.Thread(target=one) for _ in range(64)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        self.assertEqual(sum(codes.values()), 64)
        self.assertLessEqual(set(codes), {"OK", "RESOURCE_EXHAUSTED"}, codes)
        self.assertIn("OK", codes)
        self.stub.Ground(self._request(), timeout=30)  # still serving


if __name__ == "__main__":
    unittest.main()
