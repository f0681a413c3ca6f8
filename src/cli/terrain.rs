//! `--terrain SPEC` of `draco sim` and of the sim, planner and viz nodes (docs/draco3.md
//! "Terrain").

use planner::Terrain;

/// The ground's shape.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct TerrainArg {
    /// The ground's shape: flat, or stairs:rise=R,run=D,count=N[,start=X] (m): count risers
    /// up, the first start m ahead of the robot's mid-foot (0.3 by default), a 1.5 m landing,
    /// count risers down.
    #[arg(long, value_name = "SPEC", value_parser = parse_spec)]
    pub terrain: Option<String>,
}

fn parse_spec(s: &str) -> Result<String, planner::TerrainError> {
    s.parse::<Terrain>().map(|_| s.to_string())
}

impl TerrainArg {
    /// The terrain (flat when none was given).
    pub fn terrain(&self) -> Terrain {
        self.terrain
            .as_deref()
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(Terrain::flat)
    }

    /// The arguments that give a node the same terrain.
    pub fn to_args(&self) -> Vec<String> {
        match &self.terrain {
            Some(s) => vec!["--terrain".into(), s.clone()],
            None => Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        t: TerrainArg,
    }

    #[test]
    fn a_spec_is_checked_when_parsed_and_handed_on_verbatim() {
        let spec = "stairs:rise=0.15,run=0.3,count=5";
        let c = Cli::try_parse_from(["x", "--terrain", spec]).unwrap();
        assert!(!c.t.terrain().is_flat());
        assert_eq!(c.t.to_args(), ["--terrain", spec]);
        let e = Cli::try_parse_from(["x", "--terrain", "stairs:rise=0.15"])
            .err()
            .unwrap();
        assert!(e.to_string().contains("run missing"), "{e}");
        assert!(Cli::try_parse_from(["x"]).unwrap().t.terrain().is_flat());
    }
}
