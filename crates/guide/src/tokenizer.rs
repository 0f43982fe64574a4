//! The CLIP tokenizer from a diffusers `tokenizer/` folder, offline: `tokenizer.json` when
//! present, otherwise the BPE files `vocab.json` + `merges.txt` (the SD 1.5 layout), set up as
//! CLIP does it (NFC, whitespace collapsed, lower case; split on CLIP's word pattern; byte-level
//! alphabet; `</w>` end-of-word suffix). Sequences are `<|startoftext|> … <|endoftext|>`, cut
//! to the encoder's length and padded with the pad token (`<|endoftext|>` by default).

use crate::GuideError;
use std::path::{Path, PathBuf};
use tokenizers::models::bpe::BPE;
use tokenizers::normalizers::{Lowercase, NormalizerWrapper, Replace, Sequence as NormSeq, NFC};
use tokenizers::pre_tokenizers::byte_level::ByteLevel;
use tokenizers::pre_tokenizers::sequence::Sequence as PreSeq;
use tokenizers::pre_tokenizers::split::{Split, SplitPattern};
use tokenizers::pre_tokenizers::PreTokenizerWrapper;
use tokenizers::{SplitDelimiterBehavior, Tokenizer};

/// CLIP's word pattern (special tokens, contractions, letter runs, single digits, other runs).
pub const CLIP_PATTERN: &str =
    r"<\|startoftext\|>|<\|endoftext\|>|'s|'t|'re|'ve|'m|'ll|'d|[\p{L}]+|[\p{N}]|[^\s\p{L}\p{N}]+";
pub const BOS: &str = "<|startoftext|>";
pub const EOS: &str = "<|endoftext|>";

/// A CLIP tokenizer with its special ids.
pub struct ClipTokenizer {
    inner: Tokenizer,
    pub bos: u32,
    pub eos: u32,
    pub pad: u32,
    pub folder: PathBuf,
}

fn tk_err(path: &Path, e: impl std::fmt::Display) -> GuideError {
    GuideError::malformed(path, e.to_string())
}

impl ClipTokenizer {
    /// Loads the tokenizer in `folder`.
    pub fn from_folder(folder: &Path) -> Result<Self, GuideError> {
        if !folder.is_dir() {
            return Err(GuideError::Missing { path: folder.to_path_buf(), what: "the tokenizer folder".into() });
        }
        let json = folder.join("tokenizer.json");
        let inner = if json.is_file() {
            Tokenizer::from_file(&json).map_err(|e| tk_err(&json, e))?
        } else {
            let (vocab, merges) = (folder.join("vocab.json"), folder.join("merges.txt"));
            for (p, what) in [(&vocab, "the BPE vocabulary"), (&merges, "the BPE merges")] {
                if !p.is_file() {
                    return Err(GuideError::Missing {
                        path: p.clone(),
                        what: format!("{what} (or tokenizer.json in the same folder)"),
                    });
                }
            }
            let bpe = BPE::from_file(&vocab.to_string_lossy(), &merges.to_string_lossy())
                .end_of_word_suffix("</w>".into())
                .unk_token(EOS.into())
                .build()
                .map_err(|e| tk_err(&vocab, format!("BPE files do not load: {e}")))?;
            let mut t = Tokenizer::new(bpe);
            let ws = Replace::new(tokenizers::normalizers::replace::ReplacePattern::Regex(r"\s+".into()), " ")
                .map_err(|e| tk_err(folder, e))?;
            let norms: Vec<NormalizerWrapper> = vec![NFC.into(), ws.into(), Lowercase.into()];
            t.with_normalizer(Some(NormSeq::new(norms))).map_err(|e| tk_err(folder, e))?;
            let split = Split::new(SplitPattern::Regex(CLIP_PATTERN.into()), SplitDelimiterBehavior::Removed, true)
                .map_err(|e| tk_err(folder, e))?;
            let pres: Vec<PreTokenizerWrapper> = vec![split.into(), ByteLevel::new(false, true, false).into()];
            t.with_pre_tokenizer(Some(PreSeq::new(pres)));
            t
        };
        let id = |tok: &str, path: &Path| {
            inner.token_to_id(tok).ok_or_else(|| tk_err(path, format!("vocabulary has no {tok:?} token")))
        };
        let bos = id(BOS, folder)?;
        let eos = id(EOS, folder)?;
        let pad = match Self::pad_token(folder)? {
            Some(p) => id(&p, folder)?,
            None => eos,
        };
        Ok(Self { inner, bos, eos, pad, folder: folder.to_path_buf() })
    }

    /// The pad token named in `special_tokens_map.json`, if that file exists.
    fn pad_token(folder: &Path) -> Result<Option<String>, GuideError> {
        let p = folder.join("special_tokens_map.json");
        if !p.is_file() {
            return Ok(None);
        }
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&p).map_err(|e| tk_err(&p, e))?)
            .map_err(|e| tk_err(&p, format!("not JSON: {e}")))?;
        Ok(match &v["pad_token"] {
            serde_json::Value::String(s) => Some(s.clone()),
            serde_json::Value::Object(o) => o.get("content").and_then(|c| c.as_str()).map(str::to_string),
            _ => None,
        })
    }

    /// `[BOS] tokens… [EOS] [PAD]…`, exactly `len` ids (long prompts are cut, keeping EOS).
    pub fn encode(&self, text: &str, len: usize) -> Result<Vec<u32>, GuideError> {
        let enc = self.inner.encode(text, false).map_err(|e| tk_err(&self.folder, e))?;
        let mut ids = Vec::with_capacity(len);
        ids.push(self.bos);
        ids.extend(enc.get_ids().iter().copied().take(len.saturating_sub(2)));
        ids.push(self.eos);
        ids.resize(len, self.pad);
        ids.truncate(len);
        Ok(ids)
    }

    /// The tokens of `text` without special tokens (for tests and diagnostics).
    pub fn tokens(&self, text: &str) -> Result<Vec<String>, GuideError> {
        Ok(self.inner.encode(text, false).map_err(|e| tk_err(&self.folder, e))?.get_tokens().to_vec())
    }
}
