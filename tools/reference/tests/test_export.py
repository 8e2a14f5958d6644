import json
import os
import struct
import tempfile
import unittest

import torch

import export as export_cli
from potamoi_ref.checkpoint import (export_inference, load_checkpoint, load_inference, save_checkpoint)
from potamoi_ref.config import load_config
from potamoi_ref.reparam import reparameterize
from potamoi_ref.safetensors_io import (SafetensorsError, load_safetensors, save_safetensors,
                                         stored_dtypes)
from potamoi_ref.tokenizer import Tokenizer, default_tokenizer_bytes
from tests.util import inputs_for, max_rel_err, random_model


def write_bytes(path, data):
    with open(path, "wb") as f:
        f.write(data)


class SafetensorsTest(unittest.TestCase):
    def test_round_trip_and_layout(self):
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "t.safetensors")
            ts = {"a": torch.randn(3, 5), "b": torch.arange(7, dtype=torch.int64), "c": torch.ones(3, dtype=torch.uint8)}
            save_safetensors(p, ts, {"k": "v"})
            with open(p, "rb") as f:
                raw = f.read()
            (n,) = struct.unpack("<Q", raw[:8])
            self.assertEqual((8 + n) % 8, 0)
            header = json.loads(raw[8:8 + n])
            self.assertEqual(header["a"], {"dtype": "F32", "shape": [3, 5], "data_offsets": [0, 60]})
            out, meta = load_safetensors(p)
            self.assertEqual(meta, {"k": "v"})
            for k in ts:
                self.assertTrue(torch.equal(out[k], ts[k]), k)

    def test_corrupt_files(self):
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "bad.safetensors")
            write_bytes(p, b"\x01\x02")
            with self.assertRaises(SafetensorsError):
                load_safetensors(p)
            write_bytes(p, struct.pack("<Q", 1000) + b"{}")
            with self.assertRaises(SafetensorsError):
                load_safetensors(p)
            h = json.dumps({"x": {"dtype": "F32", "shape": [4], "data_offsets": [0, 8]}}).encode()
            write_bytes(p, struct.pack("<Q", len(h)) + h + b"\0" * 8)
            with self.assertRaisesRegex(SafetensorsError, "'x'"):
                load_safetensors(p)

    def test_offsets_outside_the_data_or_shared_are_refused(self):
        # Python slices count a negative offset from the end: [-8, -4] read another
        # tensor's bytes; two tensors on the same bytes loaded as if both were there.
        two = {"a": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]},
               "b": {"dtype": "F32", "shape": [1], "data_offsets": [4, 8]}}
        cases = [
            ({"x": {"dtype": "F32", "shape": [1], "data_offsets": [-8, -4]}}, "bad data_offsets"),
            ({"x": {"dtype": "F32", "shape": [-1], "data_offsets": [0, 4]}}, "non-negative"),
            ({"x": {"dtype": "F32", "shape": [1], "data_offsets": [0]}}, "two integers"),
            ({"x": {"dtype": "F32", "shape": [1]}}, "data_offsets"),
            ({**two, "c": {"dtype": "F32", "shape": [1], "data_offsets": [2, 6]}}, "overlap"),
            ([1, 2], "not a JSON object"),
        ]
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "bad.safetensors")
            for header, message in cases:
                h = json.dumps(header).encode()
                write_bytes(p, struct.pack("<Q", len(h)) + h + b"\0" * 8)
                with self.assertRaisesRegex(SafetensorsError, message, msg=str(header)):
                    load_safetensors(p)
            h = json.dumps(two).encode()
            write_bytes(p, struct.pack("<Q", len(h)) + h + b"\0" * 8)
            self.assertEqual(sorted(load_safetensors(p)[0]), ["a", "b"])


class ExportTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.cfg = load_config("tiny")
        cls.model = random_model(cls.cfg).eval()
        cls.tok = default_tokenizer_bytes(200)
        cls.x = inputs_for(cls.cfg)
        with torch.no_grad():
            cls.ref = reparameterize(cls.model)(*cls.x)

    def round_trip(self, fp16):
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "m.safetensors")
            export_inference(self.model, p, self.tok, "v-test", fp16=fp16)
            tensors, meta = load_safetensors(p)
            self.assertEqual(meta["format"], "potamoi-1")
            self.assertEqual(meta["name"], "tiny")
            self.assertEqual(meta["version"], "v-test")
            self.assertEqual(json.loads(meta["config"]), self.cfg)
            self.assertEqual(list(tensors)[-1], "tokenizer.model")
            floats = {t.dtype for k, t in tensors.items() if k != "tokenizer.model"}
            self.assertEqual(floats, {torch.float16 if fp16 else torch.float32})
            m, _, tok = load_inference(p)
        self.assertEqual(tok, self.tok)
        Tokenizer(tok)
        with torch.no_grad():
            out = m(*self.x)
        return out

    def test_f32_exact(self):
        out = self.round_trip(False)
        for a, b in zip(out["rec"] + [out["seg"]], self.ref["rec"] + [self.ref["seg"]]):
            self.assertTrue(torch.equal(a, b))

    def test_f16(self):
        out = self.round_trip(True)
        for a, b in zip(out["rec"] + [out["seg"]], self.ref["rec"] + [self.ref["seg"]]):
            self.assertLess(max_rel_err(a, b), 2e-2)

    def test_checkpoint_round_trip_and_cli(self):
        with tempfile.TemporaryDirectory() as d:
            ck = os.path.join(d, "ck.pt")
            save_checkpoint(self.model, ck, version="ck-1", epoch=3)
            m2, info = load_checkpoint(ck)
            self.assertEqual(info["epoch"], 3)
            for k, v in self.model.state_dict().items():
                self.assertTrue(torch.equal(m2.state_dict()[k], v), k)
            tok_path = os.path.join(d, "t.model")
            write_bytes(tok_path, self.tok)
            out = os.path.join(d, "from_ck.safetensors")
            export_cli.main(["--checkpoint", ck, "--tokenizer", tok_path, "--out", out])
            m3, meta, _ = load_inference(out)
            self.assertEqual(meta["version"], "ck-1")
            self.assertNotIn("mask_threshold", json.loads(meta["config"])["res_head"])
            out_t = os.path.join(d, "thr.safetensors")
            export_cli.main(["--checkpoint", ck, "--tokenizer", tok_path, "--out", out_t,
                             "--mask-threshold", "0.3"])
            self.assertEqual(json.loads(load_inference(out_t)[1]["config"])["res_head"]["mask_threshold"], 0.3)
            with self.assertRaises(SystemExit):  # out of (0, 1): a usage error, no file
                export_cli.main(["--checkpoint", ck, "--tokenizer", tok_path, "--out",
                                 os.path.join(d, "bad.safetensors"), "--mask-threshold", "1.5"])
            self.assertFalse(os.path.exists(os.path.join(d, "bad.safetensors")))
            # An exported file re-exported with a decoding change: same tensors, new config.
            out_n = os.path.join(d, "nms.safetensors")
            export_cli.main(["--checkpoint", out_t, "--out", out_n, "--nms-iou", "0.45"])
            t_tensors, t_meta = load_safetensors(out_t)
            n_tensors, n_meta = load_safetensors(out_n)
            self.assertEqual(n_meta["version"], t_meta["version"])
            n_cfg = json.loads(n_meta["config"])
            self.assertEqual(n_cfg["rec_head"]["nms_iou_threshold"], 0.45)
            self.assertNotIn("score_threshold", n_cfg["rec_head"])
            out_s = os.path.join(d, "score.safetensors")
            export_cli.main(["--checkpoint", out_n, "--out", out_s, "--score-threshold", "0.12"])
            s_cfg = json.loads(load_safetensors(out_s)[1]["config"])
            self.assertEqual(s_cfg["rec_head"]["score_threshold"], 0.12)
            out_r = os.path.join(d, "radar.safetensors")
            export_cli.main(["--checkpoint", out_s, "--out", out_r, "--radar-check",
                             "order_factor=0.5", "velocity_tolerance_mps=0.2"])
            r_rec = json.loads(load_safetensors(out_r)[1]["config"])["rec_head"]
            self.assertEqual((r_rec["radar_order_factor"], r_rec["radar_velocity_tolerance_mps"],
                              r_rec["score_threshold"]), (0.5, 0.2, 0.12))
            self.assertNotIn("radar_mismatch_factor", r_rec)
            for bad in ("order=0.5", "order_factor=x", "order_factor=0"):
                with self.assertRaises(SystemExit):
                    export_cli.main(["--checkpoint", out_s, "--out",
                                     os.path.join(d, "bad3.safetensors"), "--radar-check", bad])
            self.assertFalse(os.path.exists(os.path.join(d, "bad3.safetensors")))
            out_p = os.path.join(d, "position.safetensors")
            export_cli.main(["--checkpoint", out_r, "--out", out_p, "--position-check",
                             "mismatch_factor=0.2", "--radar-check", "mismatch_factor=0.05"])
            p_rec = json.loads(load_safetensors(out_p)[1]["config"])["rec_head"]
            self.assertEqual((p_rec["position_mismatch_factor"], p_rec["radar_mismatch_factor"],
                              p_rec["radar_order_factor"]), (0.2, 0.05, 0.5))
            self.assertNotIn("position_order_factor", p_rec)
            for bad in ("velocity_tolerance_mps=0.2", "order_factor=1.5"):
                with self.assertRaises(SystemExit):
                    export_cli.main(["--checkpoint", out_s, "--out",
                                     os.path.join(d, "bad4.safetensors"), "--position-check", bad])
            self.assertFalse(os.path.exists(os.path.join(d, "bad4.safetensors")))
            out_c = os.path.join(d, "color.safetensors")
            export_cli.main(["--checkpoint", out_p, "--out", out_c, "--color-check",
                             "share_ratio=0.4", "min_share=0.15"])
            c_rec = json.loads(load_safetensors(out_c)[1]["config"])["rec_head"]
            self.assertEqual((c_rec["color_share_ratio"], c_rec["color_min_share"],
                              c_rec["position_mismatch_factor"]), (0.4, 0.15, 0.2))
            self.assertNotIn("color_mismatch_factor", c_rec)
            for bad in ("order_factor=0.5", "share_ratio=1.5", "mismatch_factor=0"):
                with self.assertRaises(SystemExit):
                    export_cli.main(["--checkpoint", out_s, "--out",
                                     os.path.join(d, "bad5.safetensors"), "--color-check", bad])
            self.assertFalse(os.path.exists(os.path.join(d, "bad5.safetensors")))
            out_n = os.path.join(d, "count.safetensors")
            export_cli.main(["--checkpoint", out_c, "--out", out_n, "--count-check",
                             "beyond_factor=0.4"])
            n_rec = json.loads(load_safetensors(out_n)[1]["config"])["rec_head"]
            self.assertEqual((n_rec["count_beyond_factor"], n_rec["color_share_ratio"]), (0.4, 0.4))
            for bad in ("share_ratio=0.5", "beyond_factor=0", "beyond_factor=x"):
                with self.assertRaises(SystemExit):
                    export_cli.main(["--checkpoint", out_s, "--out",
                                     os.path.join(d, "bad6.safetensors"), "--count-check", bad])
            self.assertFalse(os.path.exists(os.path.join(d, "bad6.safetensors")))
            self.assertEqual(s_cfg["rec_head"]["nms_iou_threshold"], 0.45)
            self.assertEqual(n_cfg["res_head"]["mask_threshold"], 0.3)
            self.assertEqual(sorted(n_tensors), sorted(t_tensors))
            for k, v in t_tensors.items():
                self.assertTrue(torch.equal(n_tensors[k], v), k)
            with self.assertRaises(SystemExit):
                export_cli.main(["--checkpoint", out_t, "--out", os.path.join(d, "bad2.safetensors"),
                                 "--nms-iou", "0"])
            out2 = os.path.join(d, "rand.safetensors")
            export_cli.main(["--config", "tiny", "--random-init", "--seed", "0", "--out", out2, "--fp16"])
            _, meta2, tok2 = load_inference(out2)
            self.assertEqual(meta2["version"], "random-seed0")
            self.assertEqual(Tokenizer(tok2).sp.id_to_piece(2), "[CLS]")
            # Re-exported with a new threshold, an F16 file keeps its F16 tensors (it came
            # back F32, twice the size), and the same values.
            out3 = os.path.join(d, "rand-nms.safetensors")
            export_cli.main(["--checkpoint", out2, "--out", out3, "--nms-iou", "0.5"])
            self.assertEqual(stored_dtypes(out3), {"F16", "U8"})
            a_t, _ = load_safetensors(out2)
            b_t, _ = load_safetensors(out3)
            for k, v in a_t.items():
                self.assertTrue(torch.equal(b_t[k], v), k)
        with torch.no_grad():
            o = m3(*self.x)
        self.assertTrue(torch.equal(o["seg"], self.ref["seg"]))


if __name__ == "__main__":
    unittest.main()
