//! `trihelper ablate`: every method on the same episodes into OUT/<method>/, then Table II with
//! the deltas to the no-helper method (l3mvn).

use crate::eval::Summary;

/// Methods in the order of the paper's ablation table, then the baselines.
pub const METHODS: [&str; 7] = [
    "l3mvn",
    "collision",
    "exploration",
    "detection",
    "trihelper",
    "random",
    "fbe",
];

pub fn run(a: super::eval::Args) -> anyhow::Result<()> {
    let mut rows: Vec<Summary> = Vec::new();
    for m in METHODS {
        let mut args = a.clone();
        args.method = m.to_string();
        args.out = a.out.join(m);
        // One recording per method: FILE-<method>.mcap.
        args.rec.record = a.rec.record.as_ref().map(|p| {
            let stem = p.file_stem().unwrap_or_default().to_string_lossy().into_owned();
            p.with_file_name(format!("{stem}-{m}.mcap"))
        });
        eprintln!("== {m} -> {}", args.out.display());
        let (s, _) = super::eval::evaluate(&args)?;
        rows.push(s);
    }
    println!("{}", crate::eval::render_tables(&rows.iter().collect::<Vec<_>>()));
    println!("{}", deltas(&rows));
    Ok(())
}

/// Table II deltas (percentage points) of every method against l3mvn.
pub fn deltas(rows: &[Summary]) -> String {
    let Some(base) = rows.iter().find(|r| r.method == "l3mvn") else {
        return String::new();
    };
    let mut s = String::from(
        "Deltas to no-helper (l3mvn), percentage points\n\
         | Method       | Collision | Exploration | Detection |    SR |\n\
         |--------------|-----------|-------------|-----------|-------|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {:<12} | {:>+9.2} | {:>+11.2} | {:>+9.2} | {:>+5.1} |\n",
            r.method,
            (r.failures.collision - base.failures.collision) * 100.0,
            (r.failures.exploration - base.failures.exploration) * 100.0,
            (r.failures.detection - base.failures.detection) * 100.0,
            (r.sr - base.sr) * 100.0
        ));
    }
    s
}
