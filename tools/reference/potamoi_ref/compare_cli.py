"""The command line shared by the scripts that compare prediction files on one split
(query_groups.py, size_recall.py, served_answers.py, ...): --data, --split, repeated
--predictions, --names, --json."""

import argparse
import json
import os


def parse_comparison_args(description, argv=None, add_arguments=None):
    """-> (args, names): names default to the prediction files' base names.
    add_arguments(parser), if given, adds a script's own options."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test")
    p.add_argument("--predictions", action="append", required=True)
    p.add_argument("--names", nargs="*")
    p.add_argument("--json")
    if add_arguments:
        add_arguments(p)
    a = p.parse_args(argv)
    names = a.names or [os.path.basename(x) for x in a.predictions]
    if len(names) != len(a.predictions):
        p.error(f"--names: {len(names)} name(s) for {len(a.predictions)} --predictions file(s)")
    return a, names


def write_json_if_asked(args, result):
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
