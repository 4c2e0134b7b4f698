//! MAVLink 2 signing keys: a file holding the 32-byte secret as 64 hex digits (whitespace
//! anywhere is ignored), the format the mock and MAVProxy's `signing setup` key share.
//! Decoding 64 hex digits is written here rather than pulling in a crate for it.

use super::LinkError;
use std::path::Path;

#[derive(Clone, PartialEq, Eq)]
pub struct SigningKey(pub [u8; 32]);

impl std::fmt::Debug for SigningKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SigningKey(..)") // never print the secret
    }
}

impl SigningKey {
    pub fn parse(text: &str) -> Result<Self, String> {
        let digits: Vec<char> = text.chars().filter(|c| !c.is_whitespace()).collect();
        if digits.len() != 64 {
            return Err(format!(
                "expected 64 hex digits (a 32-byte secret), found {} characters",
                digits.len()
            ));
        }
        let mut key = [0u8; 32];
        for (i, pair) in digits.chunks(2).enumerate() {
            let nibble = |c: char, at: usize| {
                c.to_digit(16)
                    .map(|d| d as u8)
                    .ok_or_else(|| format!("character {} (`{c}`) is not a hex digit", at + 1))
            };
            key[i] = nibble(pair[0], 2 * i)? << 4 | nibble(pair[1], 2 * i + 1)?;
        }
        Ok(SigningKey(key))
    }

    pub fn load(path: &Path) -> Result<Self, LinkError> {
        let err = |message: String| LinkError::SigningKey {
            path: path.display().to_string(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        Self::parse(&text).map_err(err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_parse_with_whitespace_and_bad_ones_are_named() {
        let hex = "00112233445566778899aabbccddeeff 00112233445566778899AABBCCDDEEFF\n";
        let key = SigningKey::parse(hex).unwrap();
        assert_eq!(key.0[0], 0x00);
        assert_eq!(key.0[15], 0xff);
        assert_eq!(key.0[31], 0xff);
        assert!(SigningKey::parse("abcd").unwrap_err().contains("found 4"));
        let bad = format!("{}zz", &"0".repeat(62));
        assert!(
            SigningKey::parse(&bad)
                .unwrap_err()
                .contains("character 63")
        );
    }
}
