"""Smoke training on a 4-sample tiny dataset: finite loss, checkpoints, exact resume,
export of the trained checkpoint, evaluation files; optimizer groups and LR schedule."""
import collections
import json
import math
import os
import shutil
import signal
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)
import torch  # noqa: E402

from potamoi_ref import train as T  # noqa: E402
from potamoi_ref.config import load_config  # noqa: E402

from test_data import write_tiny_dataset  # noqa: E402

torch.set_num_threads(1)


def quiet(_):
    pass


def args_for(data, out, *extra):
    return T.build_parser().parse_args(["--config", "tiny", "--data", data, "--out", out, "--imgsz", "64",
                                        "--epochs", "2", "--batch", "2", "--lr", "0.01", "--threads", "1",
                                        "--seed", "3", *extra])


def assert_passed_through_at_twice_the_size(test, source, run, position_suffix):
    """An --init run at lr 0 and twice the source's input size: every tensor of `source` is in
    `run` unchanged, except MHSCA's spatial encodings (names ending in position_suffix), which
    follow the feature maps: twice the size, resized as the model resizes them at run time."""
    from potamoi_ref.infer import resize_pos
    resized = 0
    for k, v in source.items():
        if k.endswith(position_suffix):
            test.assertEqual(run[k].shape[-2:], tuple(2 * n for n in v.shape[-2:]), k)
            v = resize_pos(v, tuple(run[k].shape[-2:]))
            resized += 1
        torch.testing.assert_close(run[k], v, rtol=0, atol=0, msg=k)
    test.assertGreater(resized, 0)


class ScheduleTest(unittest.TestCase):
    def test_lr(self):
        self.assertAlmostEqual(T.lr_at(0, 100, 10, 1e-3, 1e-5), 1e-3 / 10)
        self.assertAlmostEqual(T.lr_at(9, 100, 10, 1e-3, 1e-5), 1e-5 + 0.5 * (1e-3 - 1e-5) * (1 + math.cos(math.pi * 0.09)))
        self.assertAlmostEqual(T.lr_at(50, 100, 10, 1e-3, 1e-5), (1e-3 + 1e-5) / 2)
        self.assertAlmostEqual(T.lr_at(100, 100, 10, 1e-3, 1e-5), 1e-5)

    def test_batches(self):
        a = T.epoch_batches(5, 2, 0, 0)
        self.assertEqual([len(b) for b in a], [2, 2])  # trailing single sample dropped
        self.assertEqual(a, T.epoch_batches(5, 2, 0, 0))
        self.assertNotEqual(T.epoch_batches(50, 50, 0, 0), T.epoch_batches(50, 50, 0, 1))

    def test_param_groups(self):
        from potamoi_ref.losses import PotamoiLoss
        from potamoi_ref.model import Potamoi
        cfg = load_config("tiny")
        cfg["input_size"] = [64, 64]
        m, lf = Potamoi(cfg), PotamoiLoss(cfg)
        g = T.param_groups(m, [lf], 5e-4)
        decay = {id(p) for p in g[0]["params"]}
        names = {id(p): n for n, p in m.named_parameters()}
        self.assertTrue(all(names[i].endswith("weight") for i in decay))
        self.assertTrue(all(p.dim() >= 2 for p in g[0]["params"]))
        self.assertIn(id(lf.weighting.log_vars), {id(p) for p in g[1]["params"]})
        for n, p in m.named_parameters():
            if ".bn." in n or n.endswith(".bias"):
                self.assertNotIn(id(p), decay, n)
        self.assertEqual(len(g[0]["params"]) + len(g[1]["params"]), len(list(m.parameters())) + 1)


class SmokeTrainTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.data = os.path.join(cls.tmp.name, "ds")
        write_tiny_dataset(cls.data, n_train=4, n_val=2)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def one_step_run(self, name):
        """One iteration, no validation, into tmp/NAME: the source run of an --init test."""
        out = os.path.join(self.tmp.name, name)
        T.train(args_for(self.data, out, "--max-iters", "1", "--val-every", "0", "--no-final-eval"),
                log=quiet)
        return out

    def test_two_iterations_then_resume_matches(self):
        full = os.path.join(self.tmp.name, "full")
        s = T.train(args_for(self.data, full, "--max-iters", "2", "--val-every", "0"), log=quiet)
        self.assertEqual(s["iterations"], 2)
        self.assertTrue(math.isfinite(s["final_loss"]))
        for f in ("last.pt", "best.pt", "tokenizer.model", "config.json", "summary.json",
                  "predictions_val.jsonl", "metrics_val.json"):
            self.assertTrue(os.path.exists(os.path.join(full, f)), f)
        with open(os.path.join(full, "metrics_val.json")) as f:
            self.assertEqual(json.load(f)["overall"]["samples"], 2)

        # Same run interrupted after one iteration, then resumed.
        part = os.path.join(self.tmp.name, "part")
        T.train(args_for(self.data, part, "--max-iters", "1", "--val-every", "0", "--no-final-eval"), log=quiet)
        ck = torch.load(os.path.join(part, "last.pt"))
        self.assertEqual((ck["epoch"], ck["epoch_iter"], ck["iteration"]), (0, 1, 1))
        for k in ("config", "model", "loss", "optimizer", "rng", "tokenizer"):
            self.assertIn(k, ck)
        s2 = T.train(args_for(self.data, part, "--max-iters", "2", "--val-every", "0", "--no-final-eval",
                              "--resume"), log=quiet)
        self.assertEqual(s2["iterations"], 2)
        a = torch.load(os.path.join(full, "last.pt"))
        b = torch.load(os.path.join(part, "last.pt"))
        self.assertEqual((b["epoch"], b["epoch_iter"]), (1, 0))
        for k, v in a["model"].items():
            torch.testing.assert_close(b["model"][k], v, rtol=1e-5, atol=1e-6, msg=k)
        torch.testing.assert_close(b["loss"]["weighting.log_vars"], a["loss"]["weighting.log_vars"])
        self.assertAlmostEqual(a["history"][-1]["loss"], b["history"][-1]["loss"], places=5)
        # Without validation, best.pt follows last.pt across the resume (not the first stage's).
        best = torch.load(os.path.join(part, "best.pt"))
        self.assertEqual(best["iteration"], 2)
        for k, v in b["model"].items():
            torch.testing.assert_close(best["model"][k], v, rtol=0, atol=0, msg=k)

        # The checkpoint is what the reference's checkpoint/export code reads.
        from potamoi_ref.checkpoint import export_inference, load_checkpoint, load_inference
        m, _ = load_checkpoint(os.path.join(full, "best.pt"))
        path = os.path.join(self.tmp.name, "m.safetensors")
        export_inference(m, path, a["tokenizer"], "test")
        im, meta, tok = load_inference(path)
        self.assertEqual(tok, a["tokenizer"])
        self.assertEqual(json.loads(meta["config"])["input_size"], [64, 64])

    def test_a_signal_or_a_periodic_checkpoint_leaves_a_resumable_last_pt(self):
        plain = ("--val-every", "0", "--no-final-eval", "--log-every", "1")
        full = os.path.join(self.tmp.name, "uninterrupted")
        T.train(args_for(self.data, full, "--max-iters", "3", *plain), log=quiet)
        expected = torch.load(os.path.join(full, "last.pt"))["model"]

        def assert_same_weights(out):
            got = torch.load(os.path.join(out, "last.pt"))
            self.assertEqual(got["iteration"], 3)
            for k, v in expected.items():
                torch.testing.assert_close(got["model"][k], v, rtol=1e-5, atol=1e-6, msg=k)

        # SIGTERM in the middle of the first epoch: the iteration in progress ends, last.pt is
        # written, the handler in place before the run is back, and --resume goes on from there.
        signalled = os.path.join(self.tmp.name, "signalled")
        before = signal.getsignal(signal.SIGTERM)

        def terminate_after_the_first_iteration(line):
            if line.startswith("epoch 1/2 iter 1/2 "):
                os.kill(os.getpid(), signal.SIGTERM)

        s = T.train(args_for(self.data, signalled, "--max-iters", "3", *plain),
                    log=terminate_after_the_first_iteration)
        self.assertEqual((s["signal"], s["iterations"], s["stopped_early"]), ("SIGTERM", 1, True))
        self.assertIs(signal.getsignal(signal.SIGTERM), before)
        ck = torch.load(os.path.join(signalled, "last.pt"))
        self.assertEqual((ck["epoch"], ck["epoch_iter"], ck["iteration"]), (0, 1, 1))
        T.train(args_for(self.data, signalled, "--max-iters", "3", "--resume", *plain), log=quiet)
        assert_same_weights(signalled)

        # --checkpoint-every 1: the last.pt of the first iteration (mid-epoch), taken while
        # the run goes on as a kill would leave it, resumes to the same weights.
        periodic = os.path.join(self.tmp.name, "periodic")
        killed = os.path.join(self.tmp.name, "killed")
        os.makedirs(killed)

        def keep_the_first_checkpoint(line):
            if line.endswith("(iteration 1)"):
                shutil.copyfile(os.path.join(periodic, "last.pt"), os.path.join(killed, "last.pt"))

        T.train(args_for(self.data, periodic, "--max-iters", "3", "--checkpoint-every", "1", *plain),
                log=keep_the_first_checkpoint)
        assert_same_weights(periodic)
        ck = torch.load(os.path.join(killed, "last.pt"))
        self.assertEqual((ck["epoch"], ck["epoch_iter"], ck["iteration"]), (0, 1, 1))
        T.train(args_for(self.data, killed, "--max-iters", "3", "--resume", *plain), log=quiet)
        assert_same_weights(killed)
        with self.assertRaisesRegex(ValueError, "--checkpoint-every"):
            T.train(args_for(self.data, os.path.join(self.tmp.name, "every-bad"), "--checkpoint-every", "-1",
                             *plain), log=quiet)

    def test_loss_gain_scales_the_step_like_the_learning_rate(self):
        # Without weight decay and clipping, SGD's first step is linear in lr * gradient, so
        # gain 2 at half the learning rate lands on the same weights as gain 1.
        plain = ("--max-iters", "1", "--val-every", "0", "--no-final-eval", "--weight-decay", "0",
                 "--clip-grad", "0", "--warmup-epochs", "0")
        runs = {}
        for name, gain, lr in (("g1", "1", "0.01"), ("g2", "2", "0.005"), ("g2lr", "2", "0.01")):
            out = os.path.join(self.tmp.name, name)
            T.train(args_for(self.data, out, *plain, "--loss-gain", gain, "--lr", lr), log=quiet)
            runs[name] = torch.load(os.path.join(out, "last.pt"))["model"]
        changed = False
        for k, v in runs["g1"].items():
            if not v.is_floating_point():
                continue
            torch.testing.assert_close(runs["g2"][k], v, rtol=1e-4, atol=1e-6, msg=k)
            changed = changed or not torch.allclose(runs["g2lr"][k], v, rtol=1e-4, atol=1e-6)
        self.assertTrue(changed, "gain 2 at the same learning rate should take a larger step")

    def test_init_fine_tunes_at_another_input_size(self):
        base = self.one_step_run("init-src")
        src = torch.load(os.path.join(base, "last.pt"))
        out = os.path.join(self.tmp.name, "init-128")
        lines = []
        # At lr 0 the weights (BatchNorm statistics aside) must stay the source's, now at 128x128 input.
        s = T.train(args_for(self.data, out, "--max-iters", "1", "--val-every", "0", "--no-final-eval",
                             "--imgsz", "128", "--lr", "0", "--lr-min", "0", "--init",
                             os.path.join(base, "last.pt")), log=lines.append)
        self.assertEqual(s["iterations"], 1)  # a fresh schedule: iteration count restarts
        ck = torch.load(os.path.join(out, "last.pt"))
        self.assertEqual(ck["config"]["input_size"], [128, 128])
        self.assertEqual(ck["tokenizer"], src["tokenizer"])
        with open(os.path.join(out, "tokenizer.model"), "rb") as f:
            self.assertEqual(f.read(), src["tokenizer"])
        weights = {k: v for k, v in src["model"].items() if v.is_floating_point() and "running" not in k}
        assert_passed_through_at_twice_the_size(self, weights, ck["model"], "pos_s")
        torch.testing.assert_close(ck["loss"]["weighting.log_vars"], src["loss"]["weighting.log_vars"])
        self.assertTrue(any("initialised from" in line for line in lines))
        # Layers of other sizes are refused.
        with self.assertRaisesRegex(ValueError, "does not fit"):
            T.train(args_for(self.data, os.path.join(self.tmp.name, "init-wide"), "--max-iters", "1",
                             "--config", "nano", "--init", os.path.join(base, "last.pt")), log=quiet)

    def test_init_of_a_vision_only_twin_and_of_a_restarted_part(self):
        base = self.one_step_run("twin-src")
        src = torch.load(os.path.join(base, "last.pt"))["model"]
        frozen = ("--max-iters", "1", "--val-every", "0", "--no-final-eval", "--lr", "0", "--lr-min", "0")

        def weights(k):  # BN statistics move at lr 0; weights do not
            return src[k].is_floating_point() and "running" not in k

        # A vision-only run from a camera + radar run: everything but the radar branch.
        lines = []
        T.train(args_for(self.data, os.path.join(self.tmp.name, "twin"), *frozen, "--vision-only",
                         "--init", os.path.join(base, "last.pt")), log=lines.append)
        twin = torch.load(os.path.join(self.tmp.name, "twin", "last.pt"))["model"]
        radar = [k for k in src if k.startswith(T.RADAR_BRANCH_PREFIXES)]
        self.assertTrue(radar)
        self.assertEqual(set(twin), set(src) - set(radar))
        for k in filter(weights, twin):
            torch.testing.assert_close(twin[k], src[k], rtol=0, atol=0, msg=k)
        self.assertTrue(any(f"{len(radar)} radar-branch tensors" in line for line in lines))
        # --reinit arw.: ARW starts afresh, the rest from the source.
        T.train(args_for(self.data, os.path.join(self.tmp.name, "re-arw"), *frozen, "--reinit", "arw.",
                         "--seed", "11", "--init", os.path.join(base, "last.pt")), log=quiet)
        re_arw = torch.load(os.path.join(self.tmp.name, "re-arw", "last.pt"))["model"]
        for k in filter(weights, src):
            if k.startswith("arw.") and k.endswith("weight"):
                self.assertFalse(torch.equal(re_arw[k], src[k]), k)
            elif not k.startswith("arw."):
                torch.testing.assert_close(re_arw[k], src[k], rtol=0, atol=0, msg=k)
        with self.assertRaisesRegex(ValueError, "no parameter"):
            T.train(args_for(self.data, os.path.join(self.tmp.name, "re-none"), *frozen, "--reinit", "nope.",
                             "--init", os.path.join(base, "last.pt")), log=quiet)
        with self.assertRaisesRegex(ValueError, "needs --init"):
            T.train(args_for(self.data, os.path.join(self.tmp.name, "re-alone"), *frozen, "--reinit", "arw."),
                    log=quiet)

    def test_freeze_keeps_the_named_parts_and_their_statistics(self):
        base = self.one_step_run("frz-src")
        src = torch.load(os.path.join(base, "last.pt"))["model"]
        lines = []
        T.train(args_for(self.data, os.path.join(self.tmp.name, "frz"), "--max-iters", "2", "--val-every", "0",
                         "--no-final-eval", "--freeze", "img.", "--freeze", "txt.",
                         "--init", os.path.join(base, "last.pt")), log=lines.append)
        run = torch.load(os.path.join(self.tmp.name, "frz", "last.pt"))["model"]
        moved = 0
        for k, v in src.items():
            if k.startswith(("img.", "txt.")):  # weights and BN running statistics alike
                torch.testing.assert_close(run[k], v, rtol=0, atol=0, msg=k)
            elif v.is_floating_point() and not torch.equal(run[k], v):
                moved += 1
        self.assertGreater(moved, 10)
        self.assertTrue(any(line.startswith("--freeze img., txt.: training") for line in lines))
        with self.assertRaisesRegex(ValueError, "--freeze nope.: no parameter"):
            T.train(args_for(self.data, os.path.join(self.tmp.name, "frz-none"), "--max-iters", "1",
                             "--val-every", "0", "--no-final-eval", "--freeze", "nope."), log=quiet)

    def test_zero_init_starts_the_named_parts_at_zero(self):
        base = self.one_step_run("zero-src")
        src = torch.load(os.path.join(base, "last.pt"))["model"]
        T.train(args_for(self.data, os.path.join(self.tmp.name, "zero"), "--max-iters", "1", "--val-every", "0",
                         "--no-final-eval", "--lr", "0", "--lr-min", "0", "--zero-init", "arw.",
                         "--init", os.path.join(base, "last.pt")), log=quiet)
        run = torch.load(os.path.join(self.tmp.name, "zero", "last.pt"))["model"]
        arw = [k for k in src if k.startswith("arw.")]
        self.assertTrue(arw)
        for k in arw:
            self.assertEqual(float(run[k].abs().max()), 0.0, k)
        self.assertTrue(torch.equal(run["rad.stem.0.conv.weight"], src["rad.stem.0.conv.weight"]))
        with self.assertRaisesRegex(ValueError, "--zero-init nope.: no parameter"):
            T.train(args_for(self.data, os.path.join(self.tmp.name, "zero-none"), "--max-iters", "1",
                             "--val-every", "0", "--no-final-eval", "--zero-init", "nope."), log=quiet)

    def test_rec_boost_fixes_the_task_weights_once(self):
        base = self.one_step_run("boost-src")
        s_src = torch.load(os.path.join(base, "last.pt"))["loss"]["weighting.log_vars"]
        out = os.path.join(self.tmp.name, "boost")
        boosted = ("--val-every", "0", "--no-final-eval", "--rec-boost", "4", "--epochs", "2")
        T.train(args_for(self.data, out, "--max-iters", "1", *boosted, "--init", os.path.join(base, "last.pt")),
                log=quiet)
        expected = torch.tensor([float(s_src[0]) - math.log(4), float(s_src[1])])
        s_run = torch.load(os.path.join(out, "last.pt"))["loss"]["weighting.log_vars"]
        self.assertTrue(torch.allclose(s_run, expected), (s_run, expected))
        # A resume keeps them where they are: neither trained nor boosted a second time.
        T.train(args_for(self.data, out, "--max-iters", "2", "--resume", *boosted), log=quiet)
        s_resumed = torch.load(os.path.join(out, "last.pt"))["loss"]["weighting.log_vars"]
        self.assertTrue(torch.equal(s_resumed, s_run))
        # A run initialised from the boosted one gets the boost once, not the source's on top.
        again = os.path.join(self.tmp.name, "boost-again")
        T.train(args_for(self.data, again, "--max-iters", "1", *boosted, "--init",
                         os.path.join(out, "last.pt")), log=quiet)
        s_again = torch.load(os.path.join(again, "last.pt"))["loss"]["weighting.log_vars"]
        self.assertTrue(torch.allclose(s_again, expected), (s_again, expected))
        with self.assertRaisesRegex(ValueError, "--rec-boost must be a positive number"):
            T.train(args_for(self.data, os.path.join(self.tmp.name, "boost-bad"), "--max-iters", "1",
                             "--rec-boost", "0"), log=quiet)

    def test_small_gt_growth_reaches_the_assigner(self):
        out = os.path.join(self.tmp.name, "growth")
        T.train(args_for(self.data, out, "--max-iters", "1", "--val-every", "0", "--no-final-eval",
                         "--small-gt-growth", "1"), log=quiet)
        ck = torch.load(os.path.join(out, "last.pt"))
        self.assertEqual(ck["args"]["small_gt_growth"], 1.0)
        with self.assertRaisesRegex(ValueError, "--small-gt-growth must be in"):
            T.train(args_for(self.data, os.path.join(self.tmp.name, "growth-bad"), "--max-iters", "1",
                             "--small-gt-growth", "-1"), log=quiet)

    def test_init_from_a_soup_of_two_stages(self):
        import average_checkpoints as soup_cli
        from potamoi_ref.checkpoint import export_inference, load_checkpoint
        first = os.path.join(self.one_step_run("soup-a"), "last.pt")
        second = os.path.join(self.tmp.name, "soup-b")
        T.train(args_for(self.data, second, "--max-iters", "1", "--val-every", "0", "--no-final-eval",
                         "--init", first), log=quiet)
        second = os.path.join(second, "last.pt")
        soup = os.path.join(self.tmp.name, "soup.pt")
        soup_cli.main([first, second, "--out", soup])
        ck = torch.load(soup)
        s_first, s_second = (torch.load(p)["loss"]["weighting.log_vars"] for p in (first, second))
        torch.testing.assert_close(ck["loss"]["weighting.log_vars"], (s_first + s_second) / 2)
        # At lr 0 the run starts from the soup: its weights and its task weights, nothing settled.
        out = os.path.join(self.tmp.name, "from-soup")
        lines = []
        T.train(args_for(self.data, out, "--max-iters", "1", "--val-every", "0", "--no-final-eval",
                         "--lr", "0", "--lr-min", "0", "--init", soup), log=lines.append)
        run = torch.load(os.path.join(out, "last.pt"))
        for k, v in ck["model"].items():
            torch.testing.assert_close(run["model"][k], v, rtol=0, atol=0, msg=k)
        self.assertFalse(any("uncertainty weights from" in line for line in lines))
        # With an export among the inputs there are no task weights to average: the run settles them.
        trained, info = load_checkpoint(second)
        exported = os.path.join(self.tmp.name, "soup-b.safetensors")
        export_inference(trained, exported, info["tokenizer"], "b")
        mixed = os.path.join(self.tmp.name, "mixed.pt")
        soup_cli.main([first, exported, "--out", mixed])
        self.assertNotIn("loss", torch.load(mixed))
        lines = []
        T.train(args_for(self.data, os.path.join(self.tmp.name, "from-mixed"), "--max-iters", "1",
                         "--val-every", "0", "--no-final-eval", "--init", mixed), log=lines.append)
        self.assertTrue(any("uncertainty weights from" in line for line in lines))

    def test_snapshots_along_a_run_are_its_weights_and_average(self):
        import average_checkpoints as soup_cli
        out = os.path.join(self.tmp.name, "snap")
        T.train(args_for(self.data, out, "--max-iters", "3", "--val-every", "0", "--no-final-eval",
                         "--snapshot-every", "2", "--rec-boost", "4"), log=quiet)
        # The run stopped at iteration 3: one snapshot (2); a resume to the end adds iteration 4's.
        T.train(args_for(self.data, out, "--val-every", "0", "--no-final-eval", "--resume",
                         "--snapshot-every", "2", "--rec-boost", "4"), log=quiet)
        names = sorted(os.listdir(os.path.join(out, "snapshots")))
        self.assertEqual(names, ["it000002.pt", "it000004.pt"])
        snaps = [torch.load(os.path.join(out, "snapshots", n)) for n in names]
        last = torch.load(os.path.join(out, "last.pt"))
        self.assertEqual([s["iteration"] for s in snaps], [2, 4])
        self.assertNotIn("optimizer", snaps[0])
        for k, v in last["model"].items():
            torch.testing.assert_close(snaps[1]["model"][k], v, rtol=0, atol=0, msg=k)
        a, b = snaps[0]["model"], snaps[1]["model"]
        self.assertTrue(any(not torch.equal(a[k], b[k]) for k in a))  # two points of the path
        soup = os.path.join(self.tmp.name, "snap-soup.pt")
        soup_cli.main([os.path.join(out, "snapshots", n) for n in names] + ["--out", soup])
        ck = torch.load(soup)
        self.assertEqual(ck["args"]["rec_boost"], 4.0)
        torch.testing.assert_close(ck["loss"]["weighting.log_vars"], last["loss"]["weighting.log_vars"])
        with self.assertRaises(ValueError):
            T.train(args_for(self.data, os.path.join(self.tmp.name, "snap-bad"), "--max-iters", "1",
                             "--snapshot-every", "-1"), log=quiet)

    def test_init_from_an_export_fine_tunes_its_folded_form(self):
        from potamoi_ref.checkpoint import export_inference, load_checkpoint, load_inference
        from potamoi_ref.infer import InferencePotamoi
        base = self.one_step_run("export-src")
        trained, ck = load_checkpoint(os.path.join(base, "last.pt"))
        exported = os.path.join(self.tmp.name, "src.safetensors")
        export_inference(trained, exported, ck["tokenizer"], "src")
        folded, _, _ = load_inference(exported)
        out = os.path.join(self.tmp.name, "from-export")
        lines = []
        # At lr 0 the folded weights pass through unchanged (nothing is re-estimated: no BN).
        T.train(args_for(self.data, out, "--max-iters", "2", "--val-every", "0", "--no-final-eval",
                         "--lr", "0", "--lr-min", "0", "--init", exported), log=lines.append)
        run = torch.load(os.path.join(out, "last.pt"))
        self.assertEqual(run["form"], "inference")
        self.assertEqual(run["tokenizer"], ck["tokenizer"])
        for k, v in folded.state_dict().items():
            torch.testing.assert_close(run["model"][k], v, rtol=0, atol=0, msg=k)
        # The export has no uncertainty weights: they start at log of the first batches' losses.
        s = run["loss"]["weighting.log_vars"]
        self.assertTrue(torch.isfinite(s).all())
        self.assertGreater(float(s.abs().min()), 1e-3)
        self.assertTrue(any("uncertainty weights from" in line for line in lines))
        # At another input size the folded form's spatial encodings (pos_q) are resized as the
        # model resizes them at run time; every other tensor passes through.
        larger = os.path.join(self.tmp.name, "from-export-128")
        T.train(args_for(self.data, larger, "--max-iters", "1", "--val-every", "0", "--no-final-eval",
                         "--lr", "0", "--lr-min", "0", "--imgsz", "128", "--init", exported), log=quiet)
        at_128 = torch.load(os.path.join(larger, "last.pt"))
        self.assertEqual(at_128["config"]["input_size"], [128, 128])
        assert_passed_through_at_twice_the_size(self, folded.state_dict(), at_128["model"], "pos_q")
        # Every reader of checkpoints follows the form; re-exporting gives the same tensors.
        model, _ = load_checkpoint(os.path.join(out, "last.pt"))
        self.assertIsInstance(model, InferencePotamoi)
        again = os.path.join(self.tmp.name, "again.safetensors")
        export_inference(model, again, run["tokenizer"], "again")
        re_folded, _, _ = load_inference(again)
        for k, v in folded.state_dict().items():
            torch.testing.assert_close(re_folded.state_dict()[k], v, rtol=0, atol=0, msg=k)
        # Training moves it (lr > 0), and the run resumes in the same form.
        moved = os.path.join(self.tmp.name, "from-export-lr")
        s1 = T.train(args_for(self.data, moved, "--max-iters", "1", "--val-every", "0", "--no-final-eval",
                              "--init", exported), log=quiet)
        self.assertTrue(math.isfinite(s1["final_loss"]))
        s2 = T.train(args_for(self.data, moved, "--max-iters", "2", "--val-every", "0", "--no-final-eval",
                              "--resume"), log=quiet)
        self.assertEqual(s2["iterations"], 2)
        self.assertEqual(torch.load(os.path.join(moved, "last.pt"))["form"], "inference")
        # Its vision-only twin: the folded form less the radar branch.
        T.train(args_for(self.data, os.path.join(self.tmp.name, "export-vo"), "--max-iters", "1",
                         "--vision-only", "--val-every", "0", "--no-final-eval", "--init", exported),
                log=quiet)
        vo = torch.load(os.path.join(self.tmp.name, "export-vo", "last.pt"))
        self.assertEqual(vo["form"], "inference")
        self.assertFalse(any(k.startswith(T.RADAR_BRANCH_PREFIXES) for k in vo["model"]))

    def test_vision_only_and_errors(self):
        out = os.path.join(self.tmp.name, "vo")
        s = T.train(args_for(self.data, out, "--max-iters", "1", "--vision-only", "--val-every", "0",
                             "--no-final-eval"), log=quiet)
        self.assertTrue(math.isfinite(s["final_loss"]))
        self.assertTrue(torch.load(os.path.join(out, "last.pt"))["config"]["vision_only"])
        with self.assertRaises(FileNotFoundError):
            T.train(args_for(self.data, os.path.join(self.tmp.name, "none"), "--resume"), log=quiet)
        with self.assertRaises(ValueError):
            T.train(args_for(self.data, out, "--batch", "1"), log=quiet)

    def test_downloaded_state_dicts_load_as_tensors_only(self):
        from potamoi_ref.safetensors_io import save_safetensors
        sd = {"a.weight": torch.arange(6, dtype=torch.float32).reshape(2, 3)}
        pt = os.path.join(self.tmp.name, "sd.bin")
        st = os.path.join(self.tmp.name, "model.safetensors")
        torch.save(sd, pt)
        save_safetensors(st, sd)
        for path in (pt, st):
            self.assertTrue(torch.equal(T.load_state_dict_file(path)["a.weight"], sd["a.weight"]))
        # A pickle that would build an arbitrary object (here a harmless one) is refused.
        evil = os.path.join(self.tmp.name, "evil.bin")
        torch.save({"a.weight": collections.Counter("ab")}, evil)
        with self.assertRaises(Exception):
            T.load_state_dict_file(evil)

    def test_text_init_from_hugging_face_names_and_given_tokenizer(self):
        from test_albert import hf_state_dict
        from potamoi_ref.checkpoint import load_checkpoint
        te = dict(load_config("tiny")["text_encoder"])
        sd = hf_state_dict(te)  # random tensors under AlbertModel names, the tiny sizes
        sd_path = os.path.join(self.tmp.name, "pytorch_model.bin")
        torch.save(sd, sd_path)
        first = self.one_step_run("tok-src")
        out = os.path.join(self.tmp.name, "hf")
        lines = []
        T.train(args_for(self.data, out, "--max-iters", "1", "--val-every", "0", "--no-final-eval",
                         "--lr", "0", "--text-init", sd_path,
                         "--tokenizer", os.path.join(first, "tokenizer.model")), log=lines.append)
        self.assertTrue(any("text encoder initialised" in line for line in lines))
        with open(os.path.join(first, "tokenizer.model"), "rb") as a, \
                open(os.path.join(out, "tokenizer.model"), "rb") as b:
            self.assertEqual(a.read(), b.read())
        model, _ = load_checkpoint(os.path.join(out, "last.pt"))
        emb = sd["albert.embeddings.word_embeddings.weight"]
        self.assertTrue(torch.equal(model.txt.state_dict()["tok_embd.weight"], emb))


if __name__ == "__main__":
    unittest.main()
