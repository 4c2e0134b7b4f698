//! What the simulator examples share: their two optional arguments.

/// `[ITEMS [SEEDS]]` from the command line (1 000 and 20 when absent); anything else is a
/// usage error, not silently the default.
pub fn items_and_seeds(usage: &str) -> (usize, u64) {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let parsed: Result<Vec<u64>, _> = args.iter().map(|a| a.parse::<u64>()).collect();
    match parsed.as_deref() {
        Ok([]) => (1000, 20),
        Ok([n]) => (*n as usize, 20),
        Ok([n, seeds]) => (*n as usize, *seeds),
        _ => {
            eprintln!("usage: {usage} [ITEMS [SEEDS]] (got {args:?})");
            std::process::exit(2)
        }
    }
}
