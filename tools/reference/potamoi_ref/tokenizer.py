"""ALBERT-style SentencePiece tokenizer: training a small model and encoding prompts.

Ids: <pad>=0, <unk>=1, [CLS]=2, [SEP]=3, [MASK]=4. Encoding: [CLS] pieces [SEP], at most
max_tokens including both specials, padded with 0, mask 1 on real tokens.
"""

import io
import itertools
import unicodedata

import sentencepiece as spm

PAD_ID, UNK_ID, CLS_ID, SEP_ID, MASK_ID = 0, 1, 2, 3, 4
SPIECE_UNDERLINE = "\u2581"


def _builtin_prompts():
    """~200 distinct WaterVG-style prompts built from templates (deterministic)."""
    cats = ["ship", "boat", "buoy", "pier", "kayak", "sailor", "pleasure boat", "rubbish", "vessel", "cargo ship",
            "fishing boat"]
    colors = ["red", "white", "blue", "yellow", "black", "green", "orange"]
    sizes = ["small", "large", "long", "tiny", "big"]
    where = ["on the left", "on the right", "in the middle", "near the bank", "under the bridge",
             "behind the pier", "in front of us", "far away", "close to the shore"]
    motion = ["moving towards us", "moving away", "staying still", "drifting slowly", "passing by quickly",
              "turning left"]
    dist = ["about 10 meters away", "at 25 m, ahead", "within 50 meters", "more than 100 m away",
            "at a range of 5, near us", "roughly 40 meters from our boat"]
    templates = ["the {s} {c2} {c} {w}", "find the {c2} {c} that is {m}", "where is the {s} {c} {w}?",
                 "please locate every {c} {d}", "look at the {c2} {c} {m} {w}!", "is there a {s} {c} {d}?",
                 "the {c} {w} and the {c3} {d}", "point out the two {c}s that are {m}",
                 "i want the {c2} {c} {d}, {m}", "show me the {s} {c2} {c}, which is {m} {w}",
                 "which {c} is {d} and {m}?", "the {c3} next to the {c2} {c} {w}"]
    out, seen, i = [], set(), 0
    while len(out) < 200:
        t = templates[i % len(templates)].format(
            s=sizes[(i // 12) % 5], c=cats[(i * 7) % 11], c2=colors[(i * 5 + i // 11) % 7],
            c3=cats[(i * 3 + 4) % 11], w=where[(i * 4 + i // 9) % 9], m=motion[(i + i // 6) % 6],
            d=dist[(i * 5 + i // 6) % 6])
        if t not in seen:
            seen.add(t)
            out.append(t)
        i += 1
    return out


BUILTIN_PROMPTS = _builtin_prompts()


def preprocess_text(text):
    """ALBERT text normalisation: whitespace collapse, quotes, NFKD without accents, lowercase."""
    out = " ".join(text.strip().split())
    out = out.replace("``", '"').replace("''", '"')
    out = unicodedata.normalize("NFKD", out)
    out = "".join(c for c in out if not unicodedata.combining(c))
    return out.lower()


def train_sentencepiece(texts, vocab_size=200):
    """Trains a unigram SentencePiece model on `texts`; returns the model bytes. The vocabulary
    may come out smaller than vocab_size on a small corpus (hard_vocab_limit off)."""
    buf = io.BytesIO()
    spm.SentencePieceTrainer.train(
        sentence_iterator=iter([preprocess_text(t) for t in texts]), model_writer=buf, vocab_size=vocab_size,
        model_type="unigram", pad_id=PAD_ID, unk_id=UNK_ID, bos_id=-1, eos_id=-1,
        control_symbols=["[CLS]", "[SEP]"], user_defined_symbols=["[MASK]"], normalization_rule_name="nmt_nfkc_cf",
        hard_vocab_limit=False, character_coverage=1.0, num_threads=1, minloglevel=2)
    return buf.getvalue()


class Tokenizer:
    def __init__(self, model_bytes, max_tokens=50):
        self.model_bytes = bytes(model_bytes)
        self.sp = spm.SentencePieceProcessor(model_proto=self.model_bytes)
        self.max_tokens = max_tokens
        for i, p in ((PAD_ID, "<pad>"), (UNK_ID, "<unk>"), (CLS_ID, "[CLS]"), (SEP_ID, "[SEP]"), (MASK_ID, "[MASK]")):
            if self.sp.id_to_piece(i) != p:
                raise ValueError(f"tokenizer: id {i} is '{self.sp.id_to_piece(i)}', expected '{p}'")

    @classmethod
    def from_file(cls, path, max_tokens=50):
        with open(path, "rb") as f:
            return cls(f.read(), max_tokens)

    @property
    def vocab_size(self):
        return self.sp.get_piece_size()

    def pieces(self, text):
        pieces = self.sp.encode(preprocess_text(text), out_type=str)
        out = []
        for p in pieces:
            if len(p) > 1 and p[-1] == "," and p[-2].isdigit():
                cur = self.sp.encode(p[:-1].replace(SPIECE_UNDERLINE, ""), out_type=str)
                if p[0] != SPIECE_UNDERLINE and cur and cur[0][0] == SPIECE_UNDERLINE:
                    cur = cur[1:] if len(cur[0]) == 1 else [cur[0][1:]] + cur[1:]
                out.extend(cur + [p[-1]])
            else:
                out.append(p)
        return out

    def encode(self, text, pad=True):
        """Returns (ids list, mask list, truncated flag)."""
        ids = [self.sp.piece_to_id(p) for p in self.pieces(text)]
        limit = self.max_tokens - 2
        truncated = len(ids) > limit
        ids = [CLS_ID] + ids[:limit] + [SEP_ID]
        mask = [1] * len(ids)
        if pad:
            ids += [PAD_ID] * (self.max_tokens - len(ids))
            mask += [0] * (self.max_tokens - len(mask))
        return ids, mask, truncated

    def encode_batch(self, texts, pad_to_max=True):
        """Returns (ids LongTensor [B, L], mask LongTensor [B, L], truncated list). L is
        max_tokens when pad_to_max, else the longest sequence in the batch."""
        import torch
        enc = [self.encode(t, pad=False) for t in texts]
        n = self.max_tokens if pad_to_max else max(len(e[0]) for e in enc)
        ids = [e[0] + [PAD_ID] * (n - len(e[0])) for e in enc]
        mask = [e[1] + [0] * (n - len(e[1])) for e in enc]
        return torch.tensor(ids, dtype=torch.int64), torch.tensor(mask, dtype=torch.int64), [e[2] for e in enc]


def default_tokenizer_bytes(vocab_size=200):
    return train_sentencepiece(BUILTIN_PROMPTS, vocab_size)

