"""Writes golden tokenizer pairs for tests/engine/tokenizer_test.cc from the reference.

  /usr/bin/python3 tests/engine/tokenizer_golden.py --out DIR [--max-tokens 50]

DIR/spiece.model: the reference's default SentencePiece model (trained on its built-in
prompts); DIR/golden.tsv: one line per text, tab-separated hex(UTF-8 text), hex(normalised
text), space-separated ids, truncated flag (0/1).
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools",
                                "reference"))
from potamoi_ref import tokenizer as tk  # noqa: E402

EXTRA = [
    "", " ", "\t\n  ", "The RED boat", "  the   red\tboat \n on the left  ",
    "``quoted'' text", "it''s a ``test``", "caf\u00e9 na\u00efve r\u00e9sum\u00e9 \u00c5ngstr\u00f6m",
    "at 10, 20, and 30, meters", "5,", "range 5, m,", "12,34", "a1,", "x,", "10 m, 20 m,",
    "\uff11\uff10, fullwidth", "\u00b2, superscript", "\u0663, arabic digit", "\u2460, circled",
    "ﬁne ligature", "\u00bd half", "ship\u00a0nbsp\u2003em\u3000ideographic",
    "\u4e2d\u6587 \ud55c\uad6d\uc5b4 emoji \U0001F6A2", "\u0130stanbul \u03a3\u03b1 \u1e9e",
    "A\u0301 combining", "tabs\x1cand\x1dcontrol\x1e\x1f", "\u2028line\u2029para\x85nel",
    "[CLS] [SEP] [MASK] <pad>", "the boat " * 40, "1,2,3,4,5,6,7,8,9,0," * 5,
]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--max-tokens", type=int, default=50)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    model = tk.default_tokenizer_bytes()
    with open(os.path.join(a.out, "spiece.model"), "wb") as f:
        f.write(model)
    tok = tk.Tokenizer(model, a.max_tokens)
    with open(os.path.join(a.out, "golden.tsv"), "w") as f:
        for text in list(tk.BUILTIN_PROMPTS) + EXTRA:
            ids, _, truncated = tok.encode(text, pad=False)
            norm = tk.preprocess_text(text)
            f.write("\t".join([text.encode().hex(), norm.encode().hex(), " ".join(map(str, ids)),
                               str(int(truncated))]) + "\n")


if __name__ == "__main__":
    main()
