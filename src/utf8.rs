//! Text from bytes, with the place of the first byte that is not UTF-8: every reader of a
//! file a person wrote says where to look (`read_to_string` says only that there is some).

/// Where a file stops being UTF-8.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NotUtf8 {
    /// Offset of the first byte that is not UTF-8, from 0.
    pub offset: usize,
    /// Its line, from 1.
    pub line: usize,
}

pub fn decode(bytes: Vec<u8>) -> Result<String, NotUtf8> {
    String::from_utf8(bytes).map_err(|e| {
        let offset = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..offset]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        NotUtf8 { offset, line }
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_first_bad_byte_is_placed_by_offset_and_line() {
        let bytes = b"a = 1\nb = \"\xff\"\n".to_vec();
        assert_eq!(
            super::decode(bytes),
            Err(super::NotUtf8 {
                offset: 11,
                line: 2
            })
        );
        assert_eq!(super::decode(b"ok\n".to_vec()).as_deref(), Ok("ok\n"));
    }
}
