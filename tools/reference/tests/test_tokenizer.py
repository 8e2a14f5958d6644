import unittest

from potamoi_ref.tokenizer import (BUILTIN_PROMPTS, CLS_ID, MASK_ID, PAD_ID, SEP_ID, UNK_ID, Tokenizer,
                                   default_tokenizer_bytes, preprocess_text)


class TokenizerTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tok = Tokenizer(default_tokenizer_bytes(200), max_tokens=50)

    def test_builtin_prompts(self):
        self.assertGreaterEqual(len(set(BUILTIN_PROMPTS)), 195)

    def test_special_ids(self):
        sp = self.tok.sp
        self.assertEqual([sp.id_to_piece(i) for i in (PAD_ID, UNK_ID, CLS_ID, SEP_ID, MASK_ID)],
                         ["<pad>", "<unk>", "[CLS]", "[SEP]", "[MASK]"])
        self.assertLessEqual(self.tok.vocab_size, 200)

    def test_layout_padding_mask(self):
        ids, mask, tr = self.tok.encode("the red buoy")
        n = sum(mask)
        self.assertEqual(len(ids), 50)
        self.assertEqual((ids[0], ids[n - 1]), (CLS_ID, SEP_ID))
        self.assertEqual(ids[n:], [PAD_ID] * (50 - n))
        self.assertEqual(mask, [1] * n + [0] * (50 - n))
        self.assertFalse(tr)
        self.assertEqual(self.tok.encode("", pad=False)[0], [CLS_ID, SEP_ID])

    def test_truncation(self):
        ids, mask, tr = self.tok.encode(" ".join(["the red buoy"] * 40))
        self.assertTrue(tr)
        self.assertEqual(sum(mask), 50)
        self.assertEqual((ids[0], ids[49]), (CLS_ID, SEP_ID))
        ids_b, mask_b, trs = self.tok.encode_batch(["a boat", " ".join(["ship"] * 80)], pad_to_max=False)
        self.assertEqual(trs, [False, True])
        self.assertEqual(tuple(ids_b.shape), (2, 50))

    def test_normalisation(self):
        self.assertEqual(preprocess_text("  The  ``Big''   SHIP "), 'the "big" ship')
        self.assertEqual(preprocess_text("Naïve CAFÉ"), "naive cafe")
        self.assertEqual(self.tok.encode("THE Red buoy"), self.tok.encode("the red buoy"))

    def test_digit_comma_split(self):
        pieces = self.tok.pieces("at 25, near")
        self.assertIn(",", pieces)
        self.assertFalse(any(len(p) > 1 and p.endswith(",") and p[-2].isdigit() for p in pieces))


if __name__ == "__main__":
    unittest.main()
