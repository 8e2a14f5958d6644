"""COCO RLE, the WaterVG-format reader and the torch Dataset, on a tiny dataset written here
directly in the documented format (docs/dataset.md)."""
import json
import os
import struct
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import cv2  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref.config import load_config  # noqa: E402

torch.set_num_threads(1)

RADAR_HEADER = ("timestamp,range,doppler,azimuth,elevation,power,x,y,z,comp_height,comp_velocity,"
                "u,v,label,instance")
PATTERNS = ("statement_egocentric", "question", "exclamation", "statement_imperative")
QTYPES = ("exact_features", "number", "category", "partial_features")


def _box_mask(h, w, boxes):
    m = np.zeros((h, w), np.uint8)
    for x1, y1, x2, y2 in boxes:
        m[y1:y2, x1:x2] = 1
    return m


def write_tiny_dataset(root, n_train=4, n_val=2, width=128, height=96, seed=0):
    """Writes a WaterVG-format dataset: 2 samples per frame, coloured boxes as targets,
    radar points on the targets, identity extrinsic, fx = fy = 100. Returns the ids."""
    rng = np.random.RandomState(seed)
    for d in ("image", "radar", "calib", "annotations", "splits"):
        os.makedirs(os.path.join(root, d), exist_ok=True)
    with open(os.path.join(root, "dataset.json"), "w") as f:
        json.dump({"format": "watervg-1", "generator": "test_data.py", "seed": seed,
                   "image_width": width, "image_height": height, "num_samples": n_train + n_val}, f)
    ids = {"train": [], "val": []}
    n = n_train + n_val
    fx, cx, cy = 100.0, width / 2, height / 2
    for k in range(n):
        split = "train" if k < n_train else "val"
        frame = f"{k // 2:06d}"
        sid = f"{frame}_{k % 2}"
        boxes_all = [[8 + 4 * (k % 3), 20, 40 + 4 * (k % 3), 52], [70, 30 + 2 * (k % 2), 110, 70]]
        img_path = os.path.join(root, "image", frame + ".jpg")
        if not os.path.exists(img_path):
            img = np.full((height, width, 3), (90, 120, 140), np.uint8)
            img[:height // 3] = (200, 190, 170)
            cv2.rectangle(img, tuple(boxes_all[0][:2]), (boxes_all[0][2] - 1, boxes_all[0][3] - 1), (0, 0, 220), -1)
            cv2.rectangle(img, tuple(boxes_all[1][:2]), (boxes_all[1][2] - 1, boxes_all[1][3] - 1), (240, 240, 240), -1)
            cv2.imwrite(img_path, img)
            rows = []
            for bi, (x1, y1, x2, y2) in enumerate(boxes_all):
                for _ in range(5):
                    u, v = rng.uniform(x1, x2), rng.uniform(y1, y2)
                    z = 10.0 + 10 * bi
                    x, y = (u - cx) * z / fx, (v - cy) * z / fx
                    r = float(np.sqrt(x * x + y * y + z * z))
                    rows.append(f"0.0,{r:.3f},-1.0,0,0,{rng.uniform(5, 30):.2f},{x:.3f},{y:.3f},{z:.3f},0.5,"
                                f"{-1.5 * (bi + 1):.2f},{int(round(u))},{int(round(v))},{4 - bi},{bi + 1}")
            rows.append("0.0,50.0,0.0,0,0,3.0,0.0,-100.0,5.0,0,0,-1,-1,-1,-1")  # behind/outside
            with open(os.path.join(root, "radar", frame + ".csv"), "w") as f:
                f.write(RADAR_HEADER + "\n" + "\n".join(rows) + "\n")
            with open(os.path.join(root, "calib", frame + ".txt"), "w") as f:
                f.write("t_camera_radar: 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n")
                f.write(f"camera_projection: {fx} 0 {cx} 0 0 {fx} {cy} 0 0 0 1 0\n")
        chosen = boxes_all[:1] if k % 2 == 0 else boxes_all
        targets = [{"instance": i + 1, "category": ("boat", "ship")[i], "box": b,
                    "mask": D.rle_encode(_box_mask(height, width, [b]))} for i, b in enumerate(chosen)]
        ann = {"id": sid, "frame": frame, "split": split,
               "prompt": ("the red boat on the left" if k % 2 == 0 else "where are the boats, within 30 m?"),
               "sentence_pattern": PATTERNS[k % 4], "query_type": QTYPES[k % 4],
               "waterway": ("canal", "river", "lake", "moat")[k % 4], "lighting": "day",
               "image_size": [height, width], "targets": targets,
               "mask": D.rle_encode(_box_mask(height, width, chosen), compressed=(k % 2 == 0))}
        with open(os.path.join(root, "annotations", sid + ".json"), "w") as f:
            json.dump(ann, f)
        ids[split].append(sid)
    for split, lst in ids.items():
        with open(os.path.join(root, "splits", split + ".txt"), "w") as f:
            f.write("".join(i + "\n" for i in sorted(lst)))
    with open(os.path.join(root, "splits", "test.txt"), "w") as f:
        f.write("")
    return ids


class RLETest(unittest.TestCase):
    def test_column_major_runs(self):
        m = np.array([[0, 1], [0, 1]], np.uint8)  # column 0 zeros, column 1 ones
        r = D.rle_encode(m, compressed=False)
        self.assertEqual(r, {"size": [2, 2], "counts": [2, 2]})
        np.testing.assert_array_equal(D.rle_decode(r), m)
        # Starts with a zero-length run when the first pixel is foreground.
        m = np.array([[1, 0, 0]], np.uint8)
        self.assertEqual(D.rle_encode(m, compressed=False)["counts"], [0, 1, 2])

    def test_compressed_hand_values(self):
        self.assertEqual(D.compress_counts([4]), "4")
        self.assertEqual(D.compress_counts([2, 2]), "22")
        self.assertEqual(D.compress_counts([100]), "T3")             # 100 = 4 + 3 * 32, continuation
        self.assertEqual(D.compress_counts([3, 5, 1, 2]), "351M")    # last run 2 - 5 = -3 -> 'M'
        self.assertEqual(D.decompress_counts("351M"), [3, 5, 1, 2])
        self.assertEqual(D.decompress_counts("T3"), [100])

    def test_round_trip_random(self):
        rng = np.random.RandomState(1)
        for h, w in ((1, 1), (7, 5), (64, 33)):
            m = (rng.rand(h, w) > 0.6).astype(np.uint8)
            for comp in (True, False):
                r = D.rle_encode(m, compressed=comp)
                np.testing.assert_array_equal(D.rle_decode(r), m)
                self.assertEqual(D.rle_area(r), int(m.sum()))
            counts = D.rle_encode(m, compressed=False)["counts"]
            self.assertEqual(D.decompress_counts(D.compress_counts(counts)), counts)
        self.assertEqual(D.rle_decode(D.empty_rle(3, 4)).sum(), 0)

    def test_bad_rle(self):
        with self.assertRaises(D.DatasetError):
            D.rle_decode({"size": [2, 2], "counts": [1, 2]})
        with self.assertRaises(D.DatasetError):
            D.decompress_counts("\x01")


class TinyDatasetTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.root = cls.tmp.name
        cls.ids = write_tiny_dataset(cls.root)
        from potamoi_ref.tokenizer import Tokenizer, train_sentencepiece
        prompts = [D.read_annotation(cls.root, i)["prompt"] for i in cls.ids["train"]]
        cls.tok = Tokenizer(train_sentencepiece(prompts * 10, 60), 16)
        cls.cfg = load_config("tiny")
        cls.cfg["input_size"] = [64, 64]
        cls.cfg["max_tokens"] = 16

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_reader(self):
        self.assertEqual(D.read_split(self.root, "train"), sorted(self.ids["train"]))
        ann = D.read_annotation(self.root, self.ids["train"][1])
        self.assertEqual(D.gt_boxes(ann).shape, (2, 4))
        cols = D.read_radar_csv(os.path.join(self.root, "radar", ann["frame"] + ".csv"))
        self.assertEqual(len(cols["power"]), 11)
        bad = tempfile.TemporaryDirectory()
        with open(os.path.join(bad.name, "dataset.json"), "w") as f:
            json.dump({"format": "other"}, f)
        with self.assertRaises(D.DatasetError):
            D.read_dataset_info(bad.name)
        bad.cleanup()

    def test_radar_csv_like_the_cpp_reader(self):
        # The cases of tests/data/radar_csv_test.cc: columns by name, a text column and a
        # byte-order mark passed over, "power" over "rcs", optional columns defaulted.
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "r.csv")
            cases = [
                ("z,x,y,rcs,extra,elevation,azimuth,doppler,range\r\n 10 , 1,2,3.5,hello,0,0,-1,10.2\r\n\n",
                 {"z": 10, "x": 1, "power": 3.5, "range": 10.2, "comp_velocity": 0, "u": -1, "label": -1}),
                ("\ufeffrange,doppler,azimuth,elevation,power,x,y,z\n4,0,0,0,1,1,2,3\n",
                 {"range": 4, "x": 1}),
                ("range,doppler,azimuth,elevation,rcs,x,y,z,power\n4,0,0,0,5,1,2,3,30\n", {"power": 30}),
            ]
            for text, want in cases:
                with open(p, "w", encoding="utf-8") as f:
                    f.write(text)
                cols = D.read_radar_csv(p)
                for k, v in want.items():
                    self.assertAlmostEqual(float(cols[k][0]), v, places=5, msg=(text, k))
            # The CSV's range, not |xyz| = 3.74 (a byte-order mark on 'range' swapped them).
            self.assertAlmostEqual(float(D.radar_points(cols)[0, 5]), 4.0)
            with open(p, "w") as f:
                f.write("range,doppler,azimuth,elevation,power,x,y\n1,0,0,0,1,1,2\n")
            with self.assertRaisesRegex(D.DatasetError, "lacks column"):
                D.read_radar_csv(p)

    def test_cache_is_used_only_for_its_own_dataset(self):
        # A set regenerated into the same folder (another seed) keeps its ids: the cache
        # must not feed the old scenes against the new annotations.
        from potamoi_ref import cache as C
        cfg = dict(self.cfg, rvp_norm={"mode": "none", "mean": [0, 0, 0], "std": [1, 1, 1]})
        with tempfile.TemporaryDirectory() as d:
            cdir = os.path.join(d, "cache")
            C.build_part(self.root, cdir, (64, 64), cfg["resize"], 0, 1, log=lambda *_: None)
            C.merge(self.root, cdir, (64, 64), cfg["resize"], 1)
            orig = D.WaterVGDataset
            info_path = os.path.join(self.root, "dataset.json")
            with open(info_path) as f:
                info_text = f.read()
            try:
                C.install(cdir, log=lambda *_: None)
                ds = D.WaterVGDataset(self.root, "train", cfg, self.tok)
                self.assertIsInstance(ds, C.CachedWaterVGDataset)
                info = json.loads(info_text)
                info["seed"] = info.get("seed", 0) + 1
                with open(info_path, "w") as f:
                    json.dump(info, f)
                ds = D.WaterVGDataset(self.root, "train", cfg, self.tok)
                self.assertNotIsInstance(ds, C.CachedWaterVGDataset)
            finally:
                D.WaterVGDataset = orig
                with open(info_path, "w") as f:
                    f.write(info_text)

    def test_cache_merged_from_parts_gives_the_same_items(self):
        # Built in two parts (samples interleaved) and merged: every split's items are the
        # uncached dataset's, bit for bit, and the parts are gone.
        from potamoi_ref import cache as C
        cfg = dict(self.cfg, rvp_norm={"mode": "none", "mean": [0, 0, 0], "std": [1, 1, 1]})
        with tempfile.TemporaryDirectory() as d:
            cdir = os.path.join(d, "cache")
            for part in range(2):
                C.build_part(self.root, cdir, (64, 64), cfg["resize"], part, 2, log=lambda *_: None)
            C.merge(self.root, cdir, (64, 64), cfg["resize"], 2)
            self.assertEqual(sorted(f for f in os.listdir(cdir) if f.startswith("part")), [])
            cache = C.Cache(cdir)
            for split in ("train", "val", "test"):
                plain = D.WaterVGDataset(self.root, split, cfg, self.tok)
                cached = C.CachedWaterVGDataset(self.root, split, cfg, self.tok, cache=cache)
                self.assertEqual(len(cached), len(plain))
                for i in range(len(plain)):
                    want, got = plain[i], cached[i]
                    self.assertEqual(got["id"], want["id"])
                    for key in ("image", "rvp", "mask", "boxes", "input_ids"):
                        self.assertTrue(bool((got[key] == want[key]).all()), (split, i, key))

    def test_item(self):
        ds = D.WaterVGDataset(self.root, "train", self.cfg, self.tok)
        self.assertEqual(len(ds), 4)
        it = ds[1]  # two targets
        self.assertEqual(tuple(it["image"].shape), (3, 64, 64))
        self.assertEqual(tuple(it["rvp"].shape), (3, 64, 64))
        self.assertEqual(tuple(it["input_ids"].shape), (16,))
        self.assertEqual(int(it["input_ids"][0]), 2)  # [CLS]
        self.assertEqual(int(it["attention_mask"].sum()), int((it["input_ids"] != 0).sum()))
        # Stretch: x * 64/128, y * 64/96.
        b0 = it["orig_boxes"][0]
        np.testing.assert_allclose(it["boxes"][0].numpy(), [b0[0] / 2, b0[1] * 2 / 3, b0[2] / 2, b0[3] * 2 / 3],
                                   rtol=1e-6)
        self.assertEqual(it["sentence_pattern"], "question")
        self.assertEqual(it["query_type"], "number")
        m = it["mask"]
        self.assertEqual(tuple(m.shape), (64, 64))
        self.assertEqual(set(m.unique().tolist()), {0, 1})
        # Nearest resize keeps the box interior; a pixel well inside target 2 is foreground.
        self.assertEqual(int(m[int(50 * 2 / 3), 45]), 1)
        self.assertEqual(int(m[2, 2]), 0)
        # RVP: the 10 in-image points land on/near the targets with range, velocity, power;
        # the point behind the camera is dropped; empty pixels are zero.
        rvp = it["rvp"].numpy()
        nz = rvp[0] > 0
        self.assertTrue(3 < nz.sum() <= 10)
        self.assertTrue(np.all(rvp[2][nz] > 0))
        self.assertTrue(np.all(rvp[1][nz] < 0))
        self.assertTrue(np.all(rvp[:, ~nz] == 0))
        self.assertTrue(np.all((rvp[0][nz] > 9) & (rvp[0][nz] < 25)))
        vo = dict(self.cfg, vision_only=True)
        self.assertEqual(float(D.WaterVGDataset(self.root, "train", vo, self.tok)[0]["rvp"].abs().sum()), 0.0)

    def test_collate(self):
        ds = D.WaterVGDataset(self.root, "train", self.cfg, self.tok)
        b = D.collate([ds[0], ds[1], ds[2]])
        self.assertEqual(tuple(b["image"].shape), (3, 3, 64, 64))
        self.assertEqual(tuple(b["boxes"].shape), (3, 2, 4))
        self.assertEqual(b["gt_valid"].tolist(), [[True, False], [True, True], [True, False]])
        self.assertEqual(b["id"], [ds.ids[0], ds.ids[1], ds.ids[2]])
        self.assertEqual(len(b["sentence_pattern"]), 3)
        self.assertEqual(b["mask"].dtype, torch.int64)


def with_exif_orientation(jpeg, orientation):
    """`jpeg` bytes with an EXIF APP1 segment after SOI whose only tag is Orientation."""
    ifd = struct.pack("<H", 1) + struct.pack("<HHIHH", 0x0112, 3, 1, orientation, 0)
    tiff = b"II*\x00" + struct.pack("<I", 8) + ifd + struct.pack("<I", 0)
    app1 = b"\xff\xe1" + struct.pack(">H", 2 + 6 + len(tiff)) + b"Exif\x00\x00" + tiff
    return jpeg[:2] + app1 + jpeg[2:]


class LoadImageTest(unittest.TestCase):
    def test_exif_orientation_is_ignored(self):
        # The calibration is in the stored pixel grid (data/image_read.h): no rotation.
        img = np.zeros((20, 40, 3), np.uint8)
        img[:, :10] = 255
        jpeg = cv2.imencode(".jpg", img)[1].tobytes()
        tagged = with_exif_orientation(jpeg, 6)
        self.assertEqual(cv2.imdecode(np.frombuffer(tagged, np.uint8), cv2.IMREAD_COLOR).shape[:2],
                         (40, 20), "OpenCV should honour the tag by default")
        with tempfile.TemporaryDirectory() as d:
            plain_path, tagged_path = os.path.join(d, "plain.jpg"), os.path.join(d, "tagged.jpg")
            with open(plain_path, "wb") as f:
                f.write(jpeg)
            with open(tagged_path, "wb") as f:
                f.write(tagged)
            plain, got = D.load_image_rgb(plain_path), D.load_image_rgb(tagged_path)
        self.assertEqual(got.shape, (20, 40, 3))
        np.testing.assert_array_equal(got, plain)


if __name__ == "__main__":
    unittest.main()
