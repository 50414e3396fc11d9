//! `trihelper scene`: writes a top-down map and the start frames of a scene's first episode (one
//! set per storey of a loaded building); lists what the mapping made of a glTF file's nodes;
//! exports a procedural house as glTF and its episodes in habitat's dataset format.

use anyhow::Context;
use std::path::{Path, PathBuf};
use th_world::config::WorldConfig;
use th_world::pictures::write_scene_pictures;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// House/episode preset: gibson, hm3d-v2, hm3d-v1.
    #[arg(long, default_value = "hm3d-v2")]
    pub preset: String,
    /// Run seed (the scene seed derives from it).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder for topdown.png, rgb.png, depth.png, semantic.png.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Frame width, pixels.
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    /// Frame height, pixels.
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    /// Print every node of the --scene file with the class, rule or ignore pattern that matched it.
    #[arg(long, requires = "scene")]
    pub list_nodes: bool,
    /// Write the first house as a binary glTF whose node names the default mapping classifies.
    #[arg(long)]
    pub export_gltf: Option<PathBuf>,
    /// Write that house's episodes in habitat's ObjectNav dataset format (.json.gz); their
    /// scene_id is the --export-gltf file's name.
    #[arg(long, requires = "export_gltf")]
    pub export_episodes: Option<PathBuf>,
    /// Episodes to export.
    #[arg(long, default_value_t = 10)]
    pub episodes: usize,
    #[command(flatten)]
    pub scenes: super::scene_args::SceneArgs,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let mut cfg = WorldConfig {
        preset: args.preset.clone(),
        seed: args.seed,
        width: args.width,
        height: args.height,
        ..WorldConfig::default()
    };
    args.scenes.apply_world(&mut cfg)?;
    if args.list_nodes {
        return list_nodes(&cfg);
    }
    if let Some(glb) = &args.export_gltf {
        export(&cfg, glb, args.export_episodes.as_deref(), args.episodes)?;
    }
    let Some(png) = &args.png else {
        anyhow::ensure!(
            args.export_gltf.is_some(),
            "nothing to do: pass --png DIR (pictures), --list-nodes or --export-gltf FILE"
        );
        return Ok(());
    };
    let out = write_scene_pictures(&cfg, png)?;
    for f in &out.files {
        println!("wrote {}", f.display());
    }
    println!(
        "{{\"episode\":\"{}\",\"category\":\"{}\",\"d0_m\":{:.3},\"rooms\":{},\"instances\":{},\"triangles\":{},\"navigable_m2\":{:.1},\"floors\":{}}}",
        out.episode_id, out.category, out.d0, out.rooms, out.instances, out.triangles, out.navigable_m2, out.floors
    );
    Ok(())
}

fn list_nodes(cfg: &WorldConfig) -> anyhow::Result<()> {
    let mapping = th_world::scene_files::load_mapping(cfg)?;
    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    let mut triangles = std::collections::BTreeMap::<String, usize>::new();
    for file in th_world::scene_files::scene_files(Path::new(&cfg.scene))? {
        println!("# {}", file.display());
        let nodes = th_world::assets::list_nodes_file(&file, &mapping)?;
        for n in &nodes {
            let rule = n
                .rule
                .as_deref()
                .map(|r| format!("  (rule `{r}`)"))
                .unwrap_or_default();
            println!(
                "{:<12} {:>7} tris  {}{rule}",
                n.verdict.to_string(),
                n.triangles,
                n.path
            );
            *counts.entry(n.verdict.to_string()).or_default() += 1;
            *triangles.entry(n.verdict.to_string()).or_default() += n.triangles;
        }
    }
    let line = |m: &std::collections::BTreeMap<String, usize>| {
        m.iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    eprintln!("nodes per verdict: {}", line(&counts));
    eprintln!("triangles per verdict: {}", line(&triangles));
    Ok(())
}

fn export(cfg: &WorldConfig, glb: &Path, episodes: Option<&Path>, count: usize) -> anyhow::Result<()> {
    anyhow::ensure!(
        !cfg.loads_scenes(),
        "--export-gltf writes a procedural house; drop --scene/--dataset"
    );
    let world = th_world::EmbeddedWorld::new(&WorldConfig {
        episodes: count.max(1),
        episodes_per_scene: count.max(1),
        ..cfg.clone()
    })?;
    let bundle = world.scenes().first().context("the world has no scene")?;
    th_world::assets::write_glb(glb, &bundle.scene)?;
    println!("wrote {}", glb.display());
    if let Some(path) = episodes {
        let name = glb
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let specs: Vec<_> = world
            .episode_specs()
            .iter()
            .filter(|e| e.scene_index == 0)
            .cloned()
            .collect();
        let data = th_world::dataset::episodes_to_dataset(&specs, &[&bundle.scene], &[name]);
        th_world::dataset::write_dataset(path, &data)?;
        println!("wrote {} ({} episodes)", path.display(), specs.len());
    }
    Ok(())
}
