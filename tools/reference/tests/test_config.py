import json
import unittest

from potamoi_ref.config import ConfigError, config_names, load_config, validate_config


class ConfigTest(unittest.TestCase):
    def test_all_configs_load(self):
        self.assertTrue({"sa24", "sa12", "t8", "nano", "tiny"} <= set(config_names()))
        for n in config_names():
            self.assertEqual(load_config(n)["name"], n)

    def test_training_configs_are_valid_nano(self):
        # scripts/train-default's --config files: each must validate (input size a multiple
        # of 64 included) and differ from the named `nano` only in input size and ARW mode,
        # so a stage's --init can carry the weights from one to the next.
        import os
        folder = os.path.join(os.path.dirname(__file__), "..", "train-configs")
        names = sorted(f for f in os.listdir(folder) if f.endswith(".json"))
        self.assertIn("nano-576x1024.json", names)
        nano = load_config("nano")
        calibrated = {"rec_head": ("score_threshold", "nms_iou_threshold"), "res_head": ("mask_threshold",)}
        for name in names:
            cfg = load_config(os.path.join(folder, name))
            h, w = cfg["input_size"]
            self.assertEqual(name.split("-")[1].removesuffix(".json"), f"{h}x{w}", name)
            for key in ("image_encoder", "text_encoder", "mhsca", "pan", "rec_head", "res_head"):
                skip = calibrated.get(key, ())  # thresholds are calibrated per stage
                want = {k: v for k, v in nano[key].items() if k not in skip}
                got = {k: v for k, v in cfg[key].items() if k not in skip}
                self.assertEqual(got, want, (name, key))

    def test_sa24_values(self):
        c = load_config("sa24")
        ie, te = c["image_encoder"], c["text_encoder"]
        self.assertEqual(ie["layers"], [4, 4, 12, 4])
        self.assertEqual(ie["dims"], [64, 128, 256, 512])
        self.assertEqual(ie["mixers"], ["R", "R", "R", "A"])
        self.assertEqual(c["input_size"], [640, 640])
        self.assertEqual((te["vocab_size"], te["embedding_size"], te["hidden_size"], te["num_attention_heads"],
                          te["intermediate_size"], te["num_hidden_layers"]), (30000, 128, 768, 12, 3072, 12))
        self.assertEqual(c["mhsca"]["heads"], [4, 4, 8])
        self.assertEqual(c["max_tokens"], 50)

    def test_unknown_key_rejected(self):
        c = load_config("tiny")
        c["image_encoder"]["depth_typo"] = 3
        with self.assertRaisesRegex(ConfigError, "unknown config key.*image_encoder.depth_typo"):
            validate_config(c)

    def test_missing_and_bad_type_rejected(self):
        c = load_config("tiny")
        del c["pan"]["p5"]
        with self.assertRaisesRegex(ConfigError, "missing config key.*pan.p5"):
            validate_config(c)
        c = load_config("tiny")
        c["mhsca"]["mode"] = "linear"
        with self.assertRaisesRegex(ConfigError, "mhsca.mode"):
            validate_config(c)
        c = load_config("tiny")
        c["max_tokens"] = "50"
        with self.assertRaisesRegex(ConfigError, "max_tokens"):
            validate_config(c)
        c = load_config("tiny")
        c["res_head"]["num_classes"] = 300  # the engine keeps a pixel's class in a byte
        with self.assertRaisesRegex(ConfigError, "num_classes must be in"):
            validate_config(c)

    def test_optional_arw_channel_weights(self):
        from potamoi_ref.config import arw_scaled_softmax
        c = load_config("tiny")
        self.assertFalse(arw_scaled_softmax(c))  # absent: the paper's softmax
        c["radar_encoder"]["arw_channel_weights"] = "scaled_softmax"
        self.assertTrue(arw_scaled_softmax(validate_config(c)))
        c["radar_encoder"]["arw_channel_weights"] = "sigmoid"
        with self.assertRaisesRegex(ConfigError, "arw_channel_weights"):
            validate_config(c)

    def test_optional_mask_threshold(self):
        from potamoi_ref.config import mask_threshold
        c = load_config("tiny")
        self.assertEqual(mask_threshold(c), 0.5)  # absent: the argmax
        c["res_head"]["mask_threshold"] = 0.3
        self.assertEqual(mask_threshold(validate_config(c)), 0.3)
        for bad in (0, 1.0, -0.1):
            c["res_head"]["mask_threshold"] = bad
            with self.assertRaisesRegex(ConfigError, "mask_threshold"):
                validate_config(c)
        c["res_head"]["mask_threshold"] = "0.3"
        with self.assertRaisesRegex(ConfigError, "mask_threshold"):
            validate_config(c)
        c = load_config("tiny")
        c["mask_threshold"] = 0.3  # optional only under res_head
        with self.assertRaisesRegex(ConfigError, "unknown config key"):
            validate_config(c)

    def test_optional_nms_iou_threshold(self):
        from potamoi_ref.config import nms_iou_threshold
        c = load_config("tiny")
        self.assertEqual(nms_iou_threshold(c), 0.7)  # absent: YOLOv8's
        for good in (0.45, 1.0):
            c["rec_head"]["nms_iou_threshold"] = good
            self.assertEqual(nms_iou_threshold(validate_config(c)), good)
        for bad in (0, -0.1, 1.5, "0.5"):
            c["rec_head"]["nms_iou_threshold"] = bad
            with self.assertRaisesRegex(ConfigError, "nms_iou_threshold"):
                validate_config(c)

    def test_optional_score_threshold(self):
        from potamoi_ref.config import score_threshold
        c = load_config("tiny")
        self.assertEqual(score_threshold(c), 0.25)  # absent: YOLOv8's deployment default
        for good in (0.12, 0.001):
            c["rec_head"]["score_threshold"] = good
            self.assertEqual(score_threshold(validate_config(c)), good)
        for bad in (0, 1.0, -0.1, "0.2"):
            c["rec_head"]["score_threshold"] = bad
            with self.assertRaisesRegex(ConfigError, "score_threshold"):
                validate_config(c)

    def test_optional_radar_check_values(self):
        from potamoi_ref.config import RADAR_CHECK_DEFAULTS, radar_check_params
        c = load_config("tiny")
        self.assertEqual(radar_check_params(c), RADAR_CHECK_DEFAULTS)  # absent: the engine's
        c["rec_head"]["radar_order_factor"] = 1.0  # 1: the order check off
        self.assertEqual(radar_check_params(validate_config(c))["order_factor"], 1.0)
        for key, bad in (("radar_mismatch_factor", 0), ("radar_order_factor", 1.5),
                         ("radar_velocity_tolerance_mps", -0.1),
                         ("radar_order_candidate_ratio", 2), ("radar_mismatch_factor", "0.1"),
                         ("radar_slow_factor", 0), ("radar_crossing_max_radial_mps", 101)):
            d = load_config("tiny")
            d["rec_head"][key] = bad
            with self.assertRaisesRegex(ConfigError, key):
                validate_config(d)

    def test_optional_position_check_values(self):
        from potamoi_ref.config import POSITION_CHECK_DEFAULTS, position_check_params
        c = load_config("tiny")
        self.assertEqual(position_check_params(c), POSITION_CHECK_DEFAULTS)
        c["rec_head"]["position_mismatch_factor"] = 0.5
        self.assertEqual(position_check_params(validate_config(c))["mismatch_factor"], 0.5)
        for key, bad in (("position_mismatch_factor", 0), ("position_order_factor", 1.5),
                         ("position_order_candidate_ratio", -1), ("position_order_factor", "1")):
            d = load_config("tiny")
            d["rec_head"][key] = bad
            with self.assertRaisesRegex(ConfigError, key):
                validate_config(d)

    def test_optional_color_check_values(self):
        from potamoi_ref.config import COLOR_CHECK_DEFAULTS, color_check_params
        c = load_config("tiny")
        self.assertEqual(color_check_params(c), COLOR_CHECK_DEFAULTS)  # absent: the engine's
        for key, good in (("color_mismatch_factor", 1.0), ("color_share_ratio", 0.0),
                          ("color_min_share", 1.0), ("color_candidate_ratio", 0.3)):
            d = load_config("tiny")
            d["rec_head"][key] = good
            self.assertEqual(color_check_params(validate_config(d))[key[len("color_"):]], good)
        for key, bad in (("color_mismatch_factor", 0), ("color_share_ratio", 1.5),
                         ("color_min_share", -1), ("color_candidate_ratio", "1")):
            d = load_config("tiny")
            d["rec_head"][key] = bad
            with self.assertRaisesRegex(ConfigError, key):
                validate_config(d)

    def test_optional_count_check_value(self):
        from potamoi_ref.config import COUNT_CHECK_DEFAULTS, count_check_params
        c = load_config("tiny")
        self.assertEqual(count_check_params(c), COUNT_CHECK_DEFAULTS)  # absent: the engine's
        d = load_config("tiny")
        d["rec_head"]["count_beyond_factor"] = 1.0
        self.assertEqual(count_check_params(validate_config(d))["beyond_factor"], 1.0)
        for bad in (0, 1.5, "1"):
            d = load_config("tiny")
            d["rec_head"]["count_beyond_factor"] = bad
            with self.assertRaisesRegex(ConfigError, "count_beyond_factor"):
                validate_config(d)

    def test_json_round_trip(self):
        c = load_config("nano")
        self.assertEqual(validate_config(json.loads(json.dumps(c))), c)


if __name__ == "__main__":
    unittest.main()
