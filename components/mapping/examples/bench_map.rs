//! Runs the map bench without the root binary: `cargo run --release -p th-mapping --example bench_map [frames] [subsample]`.

fn main() {
    let mut args = std::env::args().skip(1);
    let frames = args.next().and_then(|a| a.parse().ok()).unwrap_or(200);
    let mut opts = th_mapping::bench::BenchOptions {
        frames,
        ..Default::default()
    };
    if let Some(s) = args.next().and_then(|a| a.parse().ok()) {
        opts.config.subsample = s;
    }
    match th_mapping::bench::run(&opts, &mut |l| eprintln!("{l}")) {
        Ok(r) => println!("{r:?}"),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    }
}
