"""A small Python client for potamoi.v1.Grounding, used by the Python client test and by
scripts/demo until the C++ client (client/, `potamoi-client`) exists.

    python3 potamoi_client.py --address 127.0.0.1:50051 ground image.png "the boat"
    python3 potamoi_client.py --address 127.0.0.1:50051 info
    python3 potamoi_client.py --address 127.0.0.1:50051 wait   # until health SERVING

The generated stubs (grounding_pb2*.py) must be importable: put <build>/python on
PYTHONPATH or pass --stubs.
"""
import argparse
import os
import sys
import time


def _import_stubs(path=None):
    for p in filter(None, [path, os.environ.get("POTAMOI_PYTHON_STUBS")]):
        if p not in sys.path:
            sys.path.insert(0, p)
    from potamoi.v1 import grounding_pb2, grounding_pb2_grpc  # noqa: E402
    return grounding_pb2, grounding_pb2_grpc


pb, pb_grpc = None, None


def _ensure_stubs(path=None):
    global pb, pb_grpc
    if pb is None:
        pb, pb_grpc = _import_stubs(path)


try:
    _ensure_stubs()
except ImportError:
    pass  # resolved in main() with --stubs

import grpc  # noqa: E402

_IDENTITY = dict(request_serializer=lambda b: b, response_deserializer=lambda b: b)


class Client:
    def __init__(self, address, token=None, timeout=30.0):
        _ensure_stubs()
        options = [("grpc.max_send_message_length", 64 << 20),
                   ("grpc.max_receive_message_length", 64 << 20)]
        self.channel = grpc.insecure_channel(address, options=options)
        self.stub = pb_grpc.GroundingStub(self.channel)
        self.metadata = [("authorization", f"Bearer {token}")] if token else None
        self.timeout = timeout

    def health(self):
        """grpc.health.v1 Check for the whole server: 1 SERVING, 2 NOT_SERVING, -1 error.
        The request {service: ""} encodes to no bytes; the answer is field 1 (varint)."""
        check = self.channel.unary_unary("/grpc.health.v1.Health/Check", **_IDENTITY)
        try:
            answer = check(b"", timeout=5)
        except grpc.RpcError:
            return -1
        return answer[1] if len(answer) >= 2 and answer[0] == 0x08 else 0

    def wait_until_serving(self, timeout=60.0):
        deadline = time.time() + timeout
        while time.time() < deadline:
            if self.health() == 1:
                return
            time.sleep(0.1)
        raise TimeoutError("server did not report SERVING")

    def reflected_services(self):
        """Service names from grpc.reflection.v1alpha (list_services, field 7 = "")."""
        call = self.channel.stream_stream(
            "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", **_IDENTITY)
        answers = list(call(iter([b"\x3a\x00"]), timeout=5))
        return b"".join(answers).decode("latin-1")

    def model_info(self):
        return self.stub.GetModelInfo(pb.GetModelInfoRequest(), timeout=self.timeout,
                                      metadata=self.metadata)

    def ground(self, request):
        return self.stub.Ground(request, timeout=self.timeout, metadata=self.metadata)

    def ground_encoded(self, data, prompt, **kw):
        return self.ground(pb.GroundRequest(image=pb.Image(encoded=data), prompt=prompt, **kw))

    def ground_raw(self, pixels, width, height, prompt, **kw):
        raw = pb.RawImage(width=width, height=height, format=pb.PIXEL_FORMAT_RGB8, pixels=pixels)
        return self.ground(pb.GroundRequest(image=pb.Image(raw=raw), prompt=prompt, **kw))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--address", default="127.0.0.1:50051")
    parser.add_argument("--stubs", help="directory with potamoi/v1/grounding_pb2*.py")
    parser.add_argument("--token", help="bearer token")
    sub = parser.add_subparsers(dest="command", required=True)
    g = sub.add_parser("ground", help="ground a prompt on an image file")
    g.add_argument("image")
    g.add_argument("prompt")
    sub.add_parser("info", help="describe the loaded model")
    w = sub.add_parser("wait", help="wait for health SERVING")
    w.add_argument("--timeout", type=float, default=60)
    args = parser.parse_args(argv)
    _ensure_stubs(args.stubs)
    client = Client(args.address, token=args.token)
    if args.command == "wait":
        client.wait_until_serving(args.timeout)
        print("SERVING")
    elif args.command == "info":
        print(client.model_info())
    else:
        with open(args.image, "rb") as f:
            print(client.ground_encoded(f.read(), args.prompt))
    return 0


if __name__ == "__main__":
    sys.exit(main())
