//! Tokenising a prompt into lower-case words and matching phrases against it.
//!
//! Rules mark the tokens they use as consumed, so `ignored` in the spec is exactly the
//! words no rule looked at.

/// One word of the prompt.
#[derive(Clone, Debug, PartialEq)]
pub struct Token {
    /// Lower-case, with diacritics folded to ASCII where simple ("beyoncé" → "beyonce").
    pub text: String,
    pub used: bool,
}

/// The prompt's words, in order.
#[derive(Clone, Debug)]
pub struct Tokens {
    pub words: Vec<Token>,
}

/// Words that carry no meaning for any rule; never reported as ignored.
pub const STOP_WORDS: &[&str] = &[
    "a", "an", "the", "with", "and", "of", "in", "her", "his", "their", "has", "have", "having", "is", "wearing",
    "who", "that", "to", "on", "for", "at", "by", "as", "very", "some", "into", "s",
];

fn fold(c: char) -> char {
    match c {
        'à' | 'á' | 'â' | 'ä' | 'ã' | 'å' => 'a',
        'è' | 'é' | 'ê' | 'ë' => 'e',
        'ì' | 'í' | 'î' | 'ï' => 'i',
        'ò' | 'ó' | 'ô' | 'ö' | 'õ' => 'o',
        'ù' | 'ú' | 'û' | 'ü' => 'u',
        'ñ' => 'n',
        'ç' => 'c',
        other => other,
    }
}

impl Tokens {
    /// Splits on anything that is not a letter, digit or hyphen; "jet-black" stays one word
    /// and also matches the phrase "jet black" (see [`find`](Self::find)).
    pub fn new(prompt: &str) -> Self {
        let lower: String = prompt.to_lowercase().chars().map(fold).collect();
        let words = lower
            .split(|c: char| !(c.is_alphanumeric() || c == '-'))
            .map(|w| w.trim_matches('-'))
            .filter(|w| !w.is_empty())
            .map(|w| Token { text: w.to_string(), used: false })
            .collect();
        Self { words }
    }

    /// Finds `phrase` (space-separated words; a hyphenated prompt word matches the same
    /// words with spaces and vice versa) among unused tokens; returns the token range.
    pub fn find(&self, phrase: &str) -> Option<std::ops::Range<usize>> {
        let want: Vec<String> = phrase.split([' ', '-']).filter(|s| !s.is_empty()).map(str::to_string).collect();
        // Expand tokens into sub-words with a map back to token indices.
        let mut sub: Vec<(usize, &str)> = Vec::new();
        for (i, t) in self.words.iter().enumerate() {
            for part in t.text.split('-').filter(|s| !s.is_empty()) {
                sub.push((i, part));
            }
        }
        if want.is_empty() || sub.len() < want.len() {
            return None;
        }
        for start in 0..=sub.len() - want.len() {
            let window = &sub[start..start + want.len()];
            if window.iter().zip(&want).all(|((_, s), w)| *s == w) {
                let first = window[0].0;
                let last = window[window.len() - 1].0;
                // The match must cover whole tokens (no matching "black" inside "jet-black").
                let starts_clean = start == 0 || sub[start - 1].0 != first;
                let ends_clean = start + want.len() == sub.len() || sub[start + want.len()].0 != last;
                if starts_clean && ends_clean && self.words[first..=last].iter().all(|t| !t.used) {
                    return Some(first..last + 1);
                }
            }
        }
        None
    }

    /// Like [`find`](Self::find), and marks the matched tokens used.
    pub fn take(&mut self, phrase: &str) -> Option<std::ops::Range<usize>> {
        let r = self.find(phrase)?;
        for t in &mut self.words[r.clone()] {
            t.used = true;
        }
        Some(r)
    }

    /// True when `phrase` occurs, used or not (for context such as "woman" seen by the hair
    /// rules after the head rules consumed it).
    pub fn contains(&self, phrase: &str) -> bool {
        let want: Vec<&str> = phrase.split([' ', '-']).filter(|s| !s.is_empty()).collect();
        let sub: Vec<&str> = self.words.iter().flat_map(|t| t.text.split('-')).filter(|s| !s.is_empty()).collect();
        !want.is_empty() && sub.windows(want.len()).any(|w| w == want.as_slice())
    }

    /// Unused words that are not stop words, in prompt order.
    pub fn unused_words(&self) -> Vec<String> {
        self.words
            .iter()
            .filter(|t| !t.used && !STOP_WORDS.contains(&t.text.as_str()))
            .map(|t| t.text.clone())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hyphen_and_space_forms_match() {
        let mut t = Tokens::new("A serious white man with a slicked-back, jet-black hairstyle.");
        assert!(t.find("jet black").is_some());
        assert!(t.find("black").is_none(), "must not match inside jet-black");
        assert!(t.take("slicked back").is_some());
        assert!(t.find("slicked back").is_none(), "consumed");
        assert!(t.contains("slicked back"));
        let mut t2 = Tokens::new("slicked back jet black");
        assert!(t2.take("slicked-back").is_some());
        assert_eq!(t2.unused_words(), vec!["jet", "black"]);
    }

    #[test]
    fn diacritics_fold() {
        let t = Tokens::new("Beyoncé with voluminous hair");
        assert!(t.contains("beyonce"));
    }
}
