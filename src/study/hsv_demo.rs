//! placeholder until lti lands
use serde::Deserialize;
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {}
pub fn run(_ctx: &mut super::StudyContext, _cfg: &Config) -> anyhow::Result<()> {
    anyhow::bail!("hsv_demo not yet written")
}
