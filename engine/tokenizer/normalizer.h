// ALBERT text normalisation (spec §2.4), the part of AlbertTokenizer.preprocess_text that
// runs before SentencePiece, done exactly as the reference (tools/reference/potamoi_ref/
// tokenizer.py, itself following Hugging Face's AlbertTokenizer) does it in Python:
//
//   1. " ".join(text.strip().split())          whitespace per str.isspace()
//   2. replace "``" and "''" with '"'
//   3. NFKD, then drop combining marks          unicodedata.combining(c) != 0
//   4. lowercase                                 str.lower()
//
// Steps 3–4 use per-code-point tables generated at build time from /usr/bin/python3's
// unicodedata (gen_unicode_tables.py), so the Unicode version is the reference's.
// Known divergence: Python lowercases a word-final capital sigma to 'ς' (Final_Sigma);
// this normaliser always writes 'σ'.
//
// Plain std types only: this header is included next to sentencepiece_processor.h.
#pragma once

#include <string>
#include <string_view>

namespace potamoi::engine::tokenizer {

// Returns false (and leaves *out unspecified) when `text` is not valid UTF-8.
// Thread-safe; no state.
bool NormalizeAlbertText(std::string_view text, std::string* out);

// str.isdigit() of one code point (used by the "digit," re-split rule).
bool IsUnicodeDigit(char32_t cp);

// Decodes one UTF-8 code point at text[*pos], advancing *pos; false on malformed input
// (overlong forms, surrogates and values above U+10FFFF are malformed, as in Python).
bool DecodeUtf8(std::string_view text, size_t* pos, char32_t* cp);
void AppendUtf8(char32_t cp, std::string* out);

// Unicode version of the generated tables ("14.0.0").
const char* UnicodeTablesVersion();

}  // namespace potamoi::engine::tokenizer
