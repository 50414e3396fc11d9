//! `trihelper contract`: the message contract of the external-environment bridge as this binary
//! lays it out (docs/contract.md): type names, services, sizes, alignment and field offsets.

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print the layouts as JSON (what bridges/python checks itself against).
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let c = trihelper_runtime::bridge::contract_json();
    if a.json {
        println!("{}", serde_json::to_string_pretty(&c)?);
        return Ok(());
    }
    for t in trihelper_runtime::bridge::layouts() {
        println!(
            "{}  service `{}`, published by the {}, {} bytes, align {}",
            t.type_name, t.service, t.publisher, t.size, t.align
        );
        for f in &t.fields {
            println!("  {:>8}  {:<16} {}", f.offset, f.ty, f.name);
        }
    }
    Ok(())
}
