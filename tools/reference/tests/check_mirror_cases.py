"""What the tests of the prompt checks' Python mirrors (test_radar_check.py,
test_position_check.py, test_color_check.py) run alike: a tiny dataset answered exactly,
and a mirror's command line with --model."""
import json
import os

import numpy as np

from potamoi_ref import data as D
from potamoi_ref import metrics as M
from potamoi_ref.safetensors_io import save_safetensors
from test_data import write_tiny_dataset


def exact_answers(tmp, **target_fields):
    """A tiny dataset in tmp and a predictions file answering each prompt with its ground
    truth boxes at score 0.5 (plus target_fields): (predictions path, records)."""
    write_tiny_dataset(tmp, n_train=4, n_val=1)
    records = []
    for sid in D.read_split(tmp, "train"):
        gt = D.gt_boxes(D.read_annotation(tmp, sid)).tolist()
        records.append({"id": sid, "mask": None,
                        "targets": [dict(box=b, score=0.5, **target_fields) for b in gt]})
    path = os.path.join(tmp, "p.jsonl")
    M.write_predictions(path, records)
    return path, records


def expect_model_values(test, main, tmp, predictions, config_key, param, value, default):
    """main --model FILE, whose config holds rec_head[config_key] = value: its second row
    is named "model" and carries value as param (and mismatch_factor's default); a file
    that is no model fails."""
    model, js = os.path.join(tmp, "m.safetensors"), os.path.join(tmp, "model-rows.json")
    save_safetensors(model, {"w": np.zeros(2, np.float32)},
                     {"config": json.dumps({"rec_head": {config_key: value}})})
    args = ["--data", tmp, "--split", "train", "--predictions", predictions]
    test.assertEqual(main(args + ["--model", model, "--json", js]), 0)
    with open(js) as f:
        row = json.load(f)[1]
    test.assertEqual((row["name"], row["params"][param], row["params"]["mismatch_factor"]),
                     ("model", value, default))
    test.assertEqual(main(args + ["--model", predictions]), 1)  # not a model file
