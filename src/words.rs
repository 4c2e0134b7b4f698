//! Counts said in words: "1 sortie", "2 sorties". The one place a plural is chosen, so that no
//! output says "1 sorties" or "sortie(s)".

/// `n` and the noun, singular for one and plural otherwise: `count(1, "duty", "duties")` is
/// "1 duty", `count(0, "duty", "duties")` "0 duties".
pub fn count(n: impl Into<u64>, singular: &str, plural: &str) -> String {
    let n = n.into();
    format!("{n} {}", if n == 1 { singular } else { plural })
}

/// [`count`] for a noun whose plural adds an "s": `counted(2, "sortie")` is "2 sorties".
pub fn counted(n: impl Into<u64>, noun: &str) -> String {
    let n = n.into();
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// [`counted`] for a `usize` (a length).
pub fn of(n: usize, noun: &str) -> String {
    counted(n as u64, noun)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_is_singular_and_every_other_count_plural() {
        assert_eq!(counted(1u32, "sortie"), "1 sortie");
        assert_eq!(counted(0u32, "sortie"), "0 sorties");
        assert_eq!(of(5, "target group"), "5 target groups");
        assert_eq!(count(1u32, "duty", "duties"), "1 duty");
        assert_eq!(count(2u32, "duty", "duties"), "2 duties");
    }
}
