//! Builds the prior table without the root binary:
//! `cargo run -p th-policy --features minilm --example prior_build -- [MODEL_DIR] [OUT] [TEMPERATURE]`.

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let model = a.get(1).map_or("models/all-minilm-l6-v2", String::as_str);
    let out = a.get(2).map_or("config/prior_table.toml", String::as_str);
    let temperature: f32 = a.get(3).and_then(|t| t.parse().ok()).unwrap_or(0.05);
    match th_policy::write_prior_table(model.as_ref(), temperature, out.as_ref()) {
        Ok(t) => println!("wrote {out} from {}", t.model),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    }
}
