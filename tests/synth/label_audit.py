"""An independent check of the generator's labels: the prompt's text, parsed with the
grammar's own phrases (tools/synth/prompt_grammar.cc), names exactly the annotated targets
among the scene's visible objects.

It reads the text, not the `query` field, and re-implements the selection rules of
tools/synth/query_eval.h, so a grammar that says one thing while the query selects another
(or a query evaluator that drifts from its documented rules) shows up as a problem.
"""

import json
import os
import re
from dataclasses import dataclass
from typing import Optional

# prompt_grammar.cc NounsFor: category -> (singular, plural) forms.
NOUNS = {
    "pier": [("pier", "piers"), ("bridge pier", "bridge piers"), ("pillar", "pillars"),
             ("column", "columns")],
    "buoy": [("buoy", "buoys"), ("navigation buoy", "navigation buoys"),
             ("marker buoy", "marker buoys")],
    "sailor": [("sailor", "sailors"), ("person", "people"), ("crew member", "crew members"),
               ("boater", "boaters")],
    "ship": [("ship", "ships"), ("cargo ship", "cargo ships"), ("barge", "barges"),
             ("freighter", "freighters")],
    "boat": [("boat", "boats"), ("motorboat", "motorboats"), ("dinghy", "dinghies")],
    "pleasure_boat": [(f"{k} boat", f"{k} boats")
                      for k in ("pleasure", "tour", "cruise", "passenger", "sightseeing")],
    "kayak": [("kayak", "kayaks"), ("canoe", "canoes")],
    "rubbish": [("piece of rubbish", "pieces of rubbish"),
                ("piece of floating waste", "pieces of floating waste"),
                ("bit of trash", "bits of trash"), ("floating bottle", "floating bottles")],
}
# Longest first, so "pleasure boat" is not read as "boat".
NOUN_FORMS = sorted(((form, cat, plural) for cat, pairs in NOUNS.items()
                     for pair in pairs for form, plural in zip(pair, (False, True))),
                    key=lambda t: -len(t[0]))
COLORS = {"grey", "white", "brown", "red", "yellow", "green", "orange", "blue", "black"}
SIZES = {"small": "small", "tiny": "small", "little": "small", "small-sized": "small",
         "medium-sized": "medium", "mid-sized": "medium", "medium": "medium",
         "large": "large", "big": "large", "huge": "large"}
REGIONS = {
    "left": ("on the left side", "on the left", "on our left", "to the left",
             "in the left part of the view"),
    "center": ("in the middle", "in the center of the view", "in the center", "straight ahead",
               "dead ahead"),
    "right": ("on the right side", "on the right", "on our right", "to the right",
              "in the right part of the view"),
}
MOTIONS = {
    "approaching": ("approaching us", "coming toward us", "heading toward us",
                    "moving closer to us", "heading our way"),
    "moving_away": ("moving away from us", "heading away from us", "sailing away from us",
                    "going away from us"),
    "crossing": ("crossing in front of us", "crossing our path", "moving across our bow",
                 "passing across our course"),
    "stationary": ("stationary", "not moving", "standing still", "at rest", "static"),
}
SUPERLATIVES = {"nearest": "nearest", "closest": "nearest", "farthest": "farthest",
                "most distant": "farthest", "fastest": "fastest", "quickest": "fastest",
                "leftmost": "leftmost", "rightmost": "rightmost"}
COUNT_WORDS = {w: k for k, w in enumerate(
    "zero one two three four five six seven eight nine ten eleven twelve thirteen fourteen "
    "fifteen".split()) if k >= 2}

N = r"(\d+(?:\.\d+)?)"
SPEED = re.compile(r"(?:faster than|speed above|going more than) " + N +
                   r" (?:m/s|meters per second)")
BETWEEN = [re.compile(r"between " + N + r" and " + N + r" meters away"),
           re.compile(N + r" to " + N + r" m away from us")]
AT_MOST = [re.compile(p) for p in (r"within " + N + r" meters", r"within " + N + r" m\b",
                                   r"less than " + N + r" meters away", r"closer than " + N + r" m\b",
                                   r"no more than " + N + r" meters from us")]
MORE_THAN = [re.compile(p) for p in (r"farther than " + N + r" m\b",
                                     r"(?<!no )more than " + N + r" meters away",
                                     r"beyond " + N + r" meters", r"over " + N + r" m from us")]


@dataclass
class Conditions:
    category: Optional[str] = None
    plural: bool = False
    color: Optional[str] = None
    size: Optional[str] = None
    region: Optional[str] = None
    motion: Optional[str] = None
    max_distance_m: Optional[float] = None
    min_distance_m: Optional[float] = None
    min_speed_mps: Optional[float] = None
    superlative: Optional[str] = None
    count: int = 0

    def admits(self, o):
        """query_eval.h's filters on one object (visibility apart)."""
        return ((self.category is None or o["category"] == self.category)
                and (self.color is None or o.get("color") == self.color)
                and (self.size is None or o.get("size") == self.size)
                and (self.region is None or o.get("image_region") == self.region)
                and (self.motion is None or o.get("motion") == self.motion)
                and (self.max_distance_m is None or o["distance_m"] <= self.max_distance_m)
                and (self.min_distance_m is None or o["distance_m"] > self.min_distance_m)
                and (self.min_speed_mps is None or o["speed_mps"] > self.min_speed_mps))


def _take(pattern, text):
    """(match, text with the match blanked), or (None, text)."""
    m = pattern.search(text)
    return (m, text[:m.start()] + " " + text[m.end():]) if m else (None, text)


def _take_phrase(phrases, text):
    for p in sorted(phrases, key=len, reverse=True):
        m, text = _take(re.compile(r"\b" + re.escape(p) + r"\b"), text)
        if m:
            return True, text
    return False, text


def parse_prompt(prompt):
    """The conditions the prompt's text states (numbers first, so that "going more than
    3 m/s" is a speed and not a distance)."""
    t = " " + prompt.lower().rstrip(".!?") + " "
    c = Conditions()
    m, t = _take(SPEED, t)
    if m:
        c.min_speed_mps = float(m.group(1))
    for p in BETWEEN:
        m, t = _take(p, t)
        if m:
            c.min_distance_m, c.max_distance_m = float(m.group(1)), float(m.group(2))
    for p in AT_MOST:
        m, t = _take(p, t) if c.max_distance_m is None else (None, t)
        if m:
            c.max_distance_m = float(m.group(1))
    for p in MORE_THAN:
        m, t = _take(p, t) if c.min_distance_m is None else (None, t)
        if m:
            c.min_distance_m = float(m.group(1))
    for value, phrases in MOTIONS.items():
        found, t = _take_phrase(phrases, t)
        if found and c.motion is None:
            c.motion = value
    for value, phrases in REGIONS.items():
        found, t = _take_phrase(phrases, t)
        if found and c.region is None:
            c.region = value
    for word, value in SUPERLATIVES.items():
        if re.search(r"\b" + word + r"\b", t):
            c.superlative = value
    for word, k in COUNT_WORDS.items():
        if re.search(r"\b" + word + r"\b", t):
            c.count = k
    for form, category, plural in NOUN_FORMS:
        m = re.search(r"\b" + re.escape(form) + r"\b", t)
        if m:
            c.category, c.plural = category, plural
            for word in t[:m.start()].split():
                if word in COLORS:
                    c.color = word
                if word in SIZES:
                    c.size = SIZES[word]
            break
    return c


def _rank_key(superlative, o):
    x = (o["box"][0] + o["box"][2]) / 2
    return {"nearest": o["distance_m"], "farthest": -o["distance_m"], "fastest": -o["speed_mps"],
            "leftmost": x, "rightmost": -x}[superlative]


def audit_sample(a):
    """Problems (strings) with one annotation; empty when its targets are what its prompt
    says."""
    c = parse_prompt(a["prompt"])
    if c.category is None:
        return [f"{a['id']}: no category word in {a['prompt']!r}"]
    targets = {t["instance"] for t in a["targets"]}
    candidates = [o for o in a.get("objects", []) if o.get("visible", True) and c.admits(o)]
    problems = []
    if c.superlative or c.count:
        # query_eval.h: ranked by the superlative (nearest when there is none), ties to the
        # lower instance, the first max(count, 1) kept. A bare count ("the two red boats")
        # must also leave no other candidate: the text gives no ranking to choose by.
        order = sorted(candidates, key=lambda o: (_rank_key(c.superlative or "nearest", o),
                                                  o["instance"]))
        expected = {o["instance"] for o in order[:max(c.count, 1)]}
        if not c.superlative and len(candidates) != c.count:
            problems.append(f"{a['id']}: {len(candidates)} objects fit {a['prompt']!r}, "
                            f"which names {c.count}")
    else:
        expected = {o["instance"] for o in candidates}
        if c.plural != (len(targets) > 1):
            problems.append(f"{a['id']}: {len(targets)} targets for {a['prompt']!r}")
    if expected != targets:
        problems.append(f"{a['id']}: targets {sorted(targets)}, the text names "
                        f"{sorted(expected)}: {a['prompt']!r}")
    q = a.get("query", {})
    for key in ("category", "color", "size", "motion", "max_distance_m", "min_distance_m",
                "min_speed_mps"):
        if q.get(key) != getattr(c, key):
            problems.append(f"{a['id']}: query {key} {q.get(key)!r}, text {getattr(c, key)!r}")
    if q.get("image_region") != c.region:
        problems.append(f"{a['id']}: query image_region {q.get('image_region')!r}, text {c.region!r}")
    return problems


def audit_dataset(root):
    """Every problem of every sample of a generated dataset."""
    problems = []
    for name in sorted(os.listdir(os.path.join(root, "annotations"))):
        with open(os.path.join(root, "annotations", name), encoding="utf-8") as f:
            problems += audit_sample(json.load(f))
    return problems
