"""The Python client (stubs generated into the build tree) against potamoi-server-fake.

Calls Ground and GetModelInfo, checks health and server reflection by hand-encoded bytes
(no grpc_health / grpc_reflection packages needed), and stops the daemon with SIGTERM.
"""
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import unittest

STUBS = os.environ.get("POTAMOI_PYTHON_STUBS", "")
SERVER = os.environ.get("POTAMOI_SERVER_FAKE", "")
sys.path.insert(0, STUBS)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import grpc  # noqa: E402

import potamoi_client  # noqa: E402


def _wait_for_port(log_path, what, timeout=30.0):
    deadline = time.time() + timeout
    pattern = re.compile(what + r" listening on port (\d+)")
    while time.time() < deadline:
        with open(log_path) as f:
            m = pattern.search(f.read())
        if m:
            return int(m.group(1))
        time.sleep(0.05)
    raise AssertionError(f"no '{what}' port in {log_path}")


@unittest.skipUnless(STUBS and SERVER, "needs POTAMOI_PYTHON_STUBS and POTAMOI_SERVER_FAKE")
class PythonClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.log = os.path.join(cls.tmp.name, "daemon.log")
        with open(cls.log, "w") as log:
            cls.proc = subprocess.Popen(
                [SERVER, "--listen", "127.0.0.1:0", "--metrics-listen", "127.0.0.1:0",
                 "--model", "fake:batch_ms=5"],
                stdout=log, stderr=subprocess.STDOUT)
        cls.port = _wait_for_port(cls.log, "grpc")
        cls.client = potamoi_client.Client(f"127.0.0.1:{cls.port}")
        cls.client.wait_until_serving(timeout=30)

    @classmethod
    def tearDownClass(cls):
        cls.proc.send_signal(signal.SIGTERM)
        cls.proc.wait(timeout=30)
        cls.tmp.cleanup()

    def test_get_model_info(self):
        info = self.client.model_info()
        self.assertEqual(info.name, "fake")
        self.assertEqual(info.max_batch_size, 8)
        self.assertGreater(info.macs_per_sample, 0)

    def test_ground_raw_image(self):
        pb = potamoi_client.pb
        response = self.client.ground_raw(b"\x10" * (40 * 30 * 3), 40, 30, "the red buoy",
                                          request_id="py-1")
        self.assertEqual(response.request_id, "py-1")
        self.assertEqual(len(response.targets), 1)
        self.assertAlmostEqual(response.targets[0].box.x2, 30.0)
        self.assertEqual(response.timings.batch_size, 1)
        self.assertEqual(response.mask.width, 40)
        self.assertIsInstance(response, pb.GroundResponse)

    def test_bad_input_is_invalid_argument(self):
        with self.assertRaises(grpc.RpcError) as ctx:
            self.client.ground_raw(b"\x00" * 5, 40, 30, "a boat")
        self.assertEqual(ctx.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("expected 40 * 30 * 3", ctx.exception.details())

    def test_reflection_lists_the_service(self):
        self.assertIn("potamoi.v1.Grounding", self.client.reflected_services())

    def test_exit_code_after_sigterm_is_zero(self):
        # Run last-ish: a separate daemon, so the class fixture stays up.
        log = os.path.join(self.tmp.name, "second.log")
        with open(log, "w") as f:
            proc = subprocess.Popen([SERVER, "--listen", "127.0.0.1:0", "--metrics-listen", "",
                                     "--model", "fake"], stdout=f, stderr=subprocess.STDOUT)
        port = _wait_for_port(log, "grpc")
        potamoi_client.Client(f"127.0.0.1:{port}").wait_until_serving(timeout=30)
        proc.send_signal(signal.SIGTERM)
        self.assertEqual(proc.wait(timeout=30), 0)


if __name__ == "__main__":
    unittest.main()
