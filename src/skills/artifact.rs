//! [`PretrainedModule`]: what pre-training leaves for the task stage (the motor primitive module), as
//! its own loadable artifact, and the frozen `env::MotorPrimitives` the high-level controller drives.
//! A directory with
//! - `motor_primitives-<crc>.safetensors`: the policy π_θ(a | s, z^c) (`actor.*`), the encoder E_ξ
//!   (`encoder.*`) and the discriminator q_φ (`discriminator.*`), or APS's features (`aps_features.*`),
//!   named by the CRC-32 of its bytes (modules saved before that: `motor_primitives.safetensors`);
//! - `manifest.json`: schema version, kind, robot, method, φ, dimensions, progress, the full
//!   pre-training config (from which the networks are rebuilt before their weights are read) and the
//!   tensor file's name.
//!
//! Saving writes the tensor file under its new name, then the manifest: the manifest's rename is
//! the one commit point, so a save killed at any moment leaves the old module or the new one whole
//! (README "Reliability"). Loading checks the version first, then the kind, then that the tensor
//! file is the one the manifest names, then every tensor's name and shape, with a typed error for each.

use std::collections::BTreeMap;
use std::fs;
use std::io::Write;
use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::SkillError;
use super::aps::ApsFeatures;
use super::config::{Method, PretrainConfig};
use super::discriminator::Discriminator;
use super::encoder::SkillEncoder;
use super::features::FeatureKind;
use crate::env::{EnvError, MotorPrimitives};
use crate::nn::{Compute, GaussianCache, Matrix, Mlp, MlpCache, Precision, TanhGaussian, TensorSpec};
use crate::rl::checkpoint::{check_tensors, within};
use crate::rl::{CheckpointError, Sac};
use crate::run::tensor_file::{self, TensorRef};
use crate::run::write_atomic;

/// Version of the artifact layout; bumped on any incompatible change.
pub const ARTIFACT_VERSION: u32 = 1;
pub const ARTIFACT_KIND: &str = "cmsprl-motor-primitives";
pub const ARTIFACT_MANIFEST: &str = "manifest.json";
pub const ARTIFACT_TENSORS: &str = "motor_primitives.safetensors";

/// The name a module's tensor file is saved under: `motor_primitives-<CRC-32 of its bytes>.safetensors`.
fn tensor_file_name(bytes: &[u8]) -> String {
    format!("motor_primitives-{:08x}.safetensors", crate::run::tensor_file::crc32(bytes.iter().copied()))
}

/// Whether a manifest's `tensor_file` is one a save writes (a plain name in the module's folder).
fn is_tensor_file_name(name: &str) -> bool {
    let hex = name.strip_prefix("motor_primitives-").and_then(|n| n.strip_suffix(".safetensors"));
    name == ARTIFACT_TENSORS || hex.is_some_and(|h| h.len() == 8 && h.bytes().all(|b| b.is_ascii_hexdigit()))
}

/// What the manifest says about a module.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArtifactManifest {
    pub schema_version: u32,
    pub kind: String,
    /// Robot name (as `RobotModel::load` takes it).
    pub robot: String,
    pub method: Method,
    /// φ the discriminator reads, and its length.
    pub feature: FeatureKind,
    pub feature_dim: usize,
    /// |s| (without the skill), |A|, d_z, C.
    pub obs_dim: usize,
    pub action_dim: usize,
    pub skill_dim: usize,
    pub num_skills: usize,
    pub seed: u64,
    pub episodes: u64,
    pub env_steps: u64,
    pub config: PretrainConfig,
    pub tensor_file: String,
    /// The run that pre-trained it (its `run.json`'s run id; absent for a module saved outside a run
    /// folder or before run ids). Not part of [`PretrainedModule::digest`]: two runs of the same
    /// seed and config make the same module.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run_id: Option<String>,
}

/// A loaded motor primitive module.
#[derive(Clone, Debug)]
pub struct PretrainedModule {
    pub manifest: ArtifactManifest,
    actor_net: Mlp,
    head: TanhGaussian,
    actor_params: Vec<f32>,
    /// E_ξ and q_φ (all methods but APS).
    pub encoder: Option<SkillEncoder>,
    pub discriminator: Option<Discriminator>,
    /// APS's learned features (APS only).
    pub aps_features: Option<ApsFeatures>,
    input: Matrix,
    cache: MlpCache,
    gauss: GaussianCache,
}

impl PretrainedModule {
    /// Networks of the shapes `manifest` describes, weights unset (initialised from a fixed seed).
    fn build(manifest: ArtifactManifest) -> Result<Self, SkillError> {
        let c = &manifest.config;
        let head = TanhGaussian::new(manifest.action_dim);
        let actor_net = c.sac.network(manifest.obs_dim + manifest.skill_dim, head.input_dim())?;
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let (mut encoder, mut discriminator, mut aps_features) = (None, None, None);
        if manifest.method.uses_discriminator() {
            encoder = Some(SkillEncoder::new(
                manifest.num_skills,
                manifest.skill_dim,
                c.skill_std as f32,
                c.encoder_lr,
                &mut rng,
            )?);
            let disc = Discriminator::new(
                manifest.feature_dim,
                &c.discriminator_hidden,
                manifest.num_skills,
                c.discriminator_lr,
                &mut rng,
            )?;
            discriminator = Some(disc);
        } else {
            aps_features = Some(ApsFeatures::new(
                manifest.obs_dim,
                &c.aps_feature_hidden,
                manifest.skill_dim,
                c.aps_lr,
                &mut rng,
            )?);
        }
        Ok(Self {
            actor_params: vec![0.0; actor_net.param_count()],
            actor_net,
            head,
            encoder,
            discriminator,
            aps_features,
            manifest,
            input: Matrix::default(),
            cache: MlpCache::default(),
            gauss: GaussianCache::default(),
        })
    }

    /// The module of a pre-training run: copies of its policy, encoder, discriminator or APS features.
    pub fn from_parts(
        manifest: ArtifactManifest,
        sac: &Sac,
        encoder: Option<&SkillEncoder>,
        discriminator: Option<&Discriminator>,
        aps_features: Option<&ApsFeatures>,
    ) -> Result<Self, SkillError> {
        let mut m = Self::build(manifest)?;
        m.actor_params.copy_from_slice(sac.actor_params());
        m.encoder = encoder.cloned();
        m.discriminator = discriminator.cloned();
        m.aps_features = aps_features.cloned();
        Ok(m)
    }

    /// Every tensor: name, shape and the flat parameters it reads.
    fn tensors(&self) -> Vec<(TensorSpec, &[f32])> {
        let mut out: Vec<(TensorSpec, &[f32])> =
            self.actor_net.tensors("actor").into_iter().map(|s| (s, &self.actor_params[..])).collect();
        let learners = [
            ("encoder", self.encoder.as_ref().map(SkillEncoder::learner)),
            ("discriminator", self.discriminator.as_ref().map(Discriminator::learner)),
            ("aps_features", self.aps_features.as_ref().map(ApsFeatures::learner)),
        ];
        for (prefix, l) in learners.into_iter().filter_map(|(p, l)| l.map(|l| (p, l))) {
            out.extend(l.net().tensors(prefix).into_iter().map(|s| (s, l.params())));
        }
        out
    }

    /// Writes the module into `dir` (created if needed): the tensors into a file named by their
    /// content, then the manifest naming it (the commit point), then removes what the manifest no
    /// longer names (an earlier save's tensors, an interrupted save's `*.tmp`). Sets the manifest's
    /// `tensor_file` to the name written.
    pub fn save(&mut self, dir: &Path) -> Result<(), SkillError> {
        let _span = crate::run::profile::span(crate::run::profile::Phase::Io);
        fs::create_dir_all(dir).map_err(SkillError::io(dir))?;
        let tensors: Vec<TensorRef<'_>> = self
            .tensors()
            .into_iter()
            .map(|(s, flat)| TensorRef { name: s.name, shape: s.shape, data: &flat[s.range] })
            .collect();
        let meta = BTreeMap::from([
            ("kind".to_string(), ARTIFACT_KIND.to_string()),
            ("schema_version".to_string(), ARTIFACT_VERSION.to_string()),
        ]);
        let mut bytes = Vec::new();
        tensor_file::write(&mut bytes, &tensors, &meta).expect("writing into memory does not fail");
        drop(tensors);
        // Named by content, so a new module never overwrites the file the committed manifest names
        // (and the same module saved again writes the same bytes under the same name).
        let file = tensor_file_name(&bytes);
        write_atomic(&dir.join(&file), |w| w.write_all(&bytes)).map_err(CheckpointError::from)?;
        self.manifest.tensor_file = file;
        let text = crate::run::seal_json(serde_json::to_value(&self.manifest).expect("manifest serialises"));
        write_atomic(&dir.join(ARTIFACT_MANIFEST), |w| w.write_all(&text)).map_err(CheckpointError::from)?;
        fs::File::open(dir).and_then(|d| d.sync_all()).map_err(SkillError::io(dir))?;
        for entry in fs::read_dir(dir).map_err(SkillError::io(dir))?.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            let old_tensors = name.starts_with("motor_primitives") && name.ends_with(".safetensors");
            if (old_tensors && name != self.manifest.tensor_file) || name.ends_with(crate::run::TMP_SUFFIX) {
                crate::run::remove_leftover(&entry.path());
            }
        }
        Ok(())
    }

    /// The files of the module in `dir` that its manifest commits: the manifest and the tensor file it
    /// names (what a copy of the module takes; anything else in `dir` is a save's leftover).
    pub fn committed_files(dir: &Path) -> Result<[String; 2], SkillError> {
        let path = dir.join(ARTIFACT_MANIFEST);
        let text = fs::read(&path).map_err(SkillError::io(&path))?;
        let manifest = Self::read_manifest(&text).map_err(within(&path))?;
        Ok([ARTIFACT_MANIFEST.to_string(), manifest.tensor_file])
    }

    /// The module's content as a short digest: CRC-32 of its manifest and of its tensor file, with
    /// the tensor file's length. A task run records it, so that a module retrained or replaced in
    /// place under the same path is not taken for the one the run was trained over.
    pub fn digest(dir: &Path) -> Result<String, SkillError> {
        let path = dir.join(ARTIFACT_MANIFEST);
        let manifest_bytes = fs::read(&path).map_err(SkillError::io(&path))?;
        let manifest = Self::read_manifest(&manifest_bytes).map_err(within(&path))?;
        let tensors_path = dir.join(&manifest.tensor_file);
        let tensors = fs::read(&tensors_path).map_err(SkillError::io(&tensors_path))?;
        // The manifest as the file's content, not its bytes or this build's reading of it: the JSON
        // value as written, without its seal and its thread count (which a resume may change without
        // changing a bit of the module). A field a later build adds to the config does not change it.
        let mut content: serde_json::Value = serde_json::from_slice(&manifest_bytes)
            .map_err(|e| CheckpointError::BadManifest(e.to_string()))
            .map_err(within(&path))?;
        if let Some(map) = content.as_object_mut() {
            map.remove("crc32");
            map.remove("run_id");
            // The tensor file's name is its content, which the digest reads anyway; as the name
            // modules had before names carried it, a module's digest is the same from every build.
            map.insert("tensor_file".into(), ARTIFACT_TENSORS.into());
            if let Some(config) = map.get_mut("config").and_then(|c| c.as_object_mut()) {
                config.remove("threads");
                if let Some(run) = config.get_mut(crate::run::settings::BLOCK).and_then(|r| r.as_object_mut()) {
                    run.remove("threads");
                }
            }
        }
        let content = serde_json::to_vec(&content).expect("manifest serialises");
        let crc = |bytes: &[u8]| crate::run::tensor_file::crc32(bytes.iter().copied());
        Ok(format!("crc32 {:08x} {:08x} {}", crc(&content), crc(&tensors), tensors.len()))
    }

    /// The manifest in `text`, checked: version, kind, its config, and the fields that repeat the config.
    fn read_manifest(text: &[u8]) -> Result<ArtifactManifest, CheckpointError> {
        let bad = CheckpointError::BadManifest;
        let mut value: serde_json::Value = serde_json::from_slice(text).map_err(|e| bad(e.to_string()))?;
        let found = value.get("schema_version").and_then(|v| v.as_u64()).unwrap_or(0) as u32;
        if found != ARTIFACT_VERSION {
            return Err(CheckpointError::Version { found, expected: ARTIFACT_VERSION });
        }
        crate::run::unseal_json(&mut value).map_err(bad)?;
        let kind = value.get("kind").and_then(|v| v.as_str()).unwrap_or("");
        if kind != ARTIFACT_KIND {
            return Err(CheckpointError::Mismatch { what: "kind", expected: ARTIFACT_KIND.into(), found: kind.into() });
        }
        // A module saved before the run-settings block kept its seed only beside its config.
        let seed = value.get("seed").cloned();
        if let Some(config) = value.get_mut("config") {
            crate::run::settings::lift_json(config, seed).map_err(|e| bad(format!("config: {e}")))?;
        }
        let manifest: ArtifactManifest = serde_json::from_value(value).map_err(|e| bad(e.to_string()))?;
        manifest.config.validate().map_err(|e| bad(format!("config: {e}")))?;
        if manifest.seed != manifest.config.run.seed {
            return Err(bad(format!("seed is {}, its config says {}", manifest.seed, manifest.config.run.seed)));
        }
        // The manifest repeats what its config says; a copy that disagrees is a damaged file.
        let c = &manifest.config;
        let agree = [("num_skills", manifest.num_skills, c.num_skills), ("skill_dim", manifest.skill_dim, c.skill_dim)];
        for (what, top, config) in agree {
            if top != config {
                return Err(bad(format!("{what} is {top}, its config says {config}")));
            }
        }
        if manifest.method != c.method {
            return Err(bad(format!("method is {}, its config says {}", manifest.method, c.method)));
        }
        // The networks are built from these before they are compared with the robot.
        let dims =
            [("obs_dim", manifest.obs_dim), ("action_dim", manifest.action_dim), ("feature_dim", manifest.feature_dim)];
        for (what, dim) in dims {
            if !(1..=crate::rl::sac::MAX_DIM).contains(&dim) {
                return Err(bad(format!("{what} is {dim}, not in 1..={}", crate::rl::sac::MAX_DIM)));
            }
        }
        Ok(manifest)
    }

    /// Loads a module saved by [`Self::save`], checking version, kind, config, names and shapes.
    pub fn load(dir: &Path) -> Result<Self, SkillError> {
        let path = dir.join(ARTIFACT_MANIFEST);
        let text = fs::read(&path).map_err(SkillError::io(&path))?;
        let manifest = Self::read_manifest(&text).map_err(within(&path))?;
        let mut m = Self::build(manifest)?;
        let tensor_path = dir.join(&m.manifest.tensor_file);
        if !is_tensor_file_name(&m.manifest.tensor_file) {
            let why = format!("tensor_file {:?} is not a module's tensor file name", m.manifest.tensor_file);
            return Err(within(&path)(CheckpointError::BadManifest(why)).into());
        }
        let bytes = fs::read(&tensor_path).map_err(SkillError::io(&tensor_path))?;
        let (mut stored, _) = tensor_file::decode(&bytes)
            .map_err(|source| CheckpointError::TensorFile { path: tensor_path.clone(), source })?;
        // A whole tensor file under another's name: another module's, or an older save's.
        if m.manifest.tensor_file != ARTIFACT_TENSORS && tensor_file_name(&bytes) != m.manifest.tensor_file {
            return Err(within(&tensor_path)(CheckpointError::Inconsistent {
                file: m.manifest.tensor_file.clone(),
                expected: m.manifest.tensor_file.clone(),
                found: tensor_file_name(&bytes),
            })
            .into());
        }
        // Check every tensor before copying any.
        let expected: Vec<(String, Vec<usize>)> = m.tensors().into_iter().map(|(s, _)| (s.name, s.shape)).collect();
        check_tensors(&stored, &expected).map_err(within(&tensor_path))?;
        let mut take = |specs: Vec<TensorSpec>, flat: &mut [f32]| {
            for s in specs {
                flat[s.range].copy_from_slice(&stored.remove(&s.name).expect("checked above").data);
            }
        };
        take(m.actor_net.tensors("actor"), &mut m.actor_params);
        let learners = [
            ("encoder", m.encoder.as_mut().map(SkillEncoder::learner_mut)),
            ("discriminator", m.discriminator.as_mut().map(Discriminator::learner_mut)),
            ("aps_features", m.aps_features.as_mut().map(ApsFeatures::learner_mut)),
        ];
        for (prefix, l) in learners.into_iter().filter_map(|(p, l)| l.map(|l| (p, l))) {
            let specs = l.net().tensors(prefix);
            take(specs, l.params_mut());
        }
        Ok(m)
    }

    pub fn obs_dim(&self) -> usize {
        self.manifest.obs_dim
    }
    pub fn action_dim(&self) -> usize {
        self.manifest.action_dim
    }
    pub fn skill_dim(&self) -> usize {
        self.manifest.skill_dim
    }
    pub fn actor_params(&self) -> &[f32] {
        &self.actor_params
    }

    /// π_θ(a | s, z^c): the mean action tanh(μ) when `deterministic`, else a sample drawn from `rng`.
    pub fn act(
        &mut self,
        obs: &[f32],
        skill: &[f32],
        deterministic: bool,
        rng: &mut impl rand::Rng,
        action: &mut [f32],
    ) -> Result<(), SkillError> {
        let _span = crate::run::profile::span(crate::run::profile::Phase::Policy);
        self.forward(obs, skill)?;
        check_len("action length", self.action_dim(), action.len())?;
        let head = self.cache.output();
        if deterministic {
            self.head.mean_action(head.view(), action);
        } else {
            use rand::RngExt;
            let eps: Vec<f32> = (0..self.manifest.action_dim).map(|_| rng.sample(StandardNormal)).collect();
            self.head.sample(head.view(), &eps, &mut self.gauss);
            action.copy_from_slice(self.gauss.action().data());
        }
        Ok(())
    }

    /// The actor's last hidden layer at (s, z^c): its post-ReLU activations, `hidden_width` values
    /// (the hidden vector the paper's Fig. 8 embeds).
    pub fn hidden(&mut self, obs: &[f32], skill: &[f32]) -> Result<Vec<f32>, SkillError> {
        self.forward(obs, skill)?;
        Ok(self.cache.last_hidden().to_vec())
    }

    /// The actor network's forward pass on one (s, z^c), into the cache.
    fn forward(&mut self, obs: &[f32], skill: &[f32]) -> Result<(), SkillError> {
        check_len("observation length", self.obs_dim(), obs.len())?;
        check_len("skill length", self.skill_dim(), skill.len())?;
        self.input.resize(1, obs.len() + skill.len());
        let d = self.input.data_mut();
        d[..obs.len()].copy_from_slice(obs);
        d[obs.len()..].copy_from_slice(skill);
        // f32 on every CPU, so a module acts alike everywhere (docs/method.md "What runs in f32 in every run").
        self.actor_net.forward(&self.actor_params, &[&self.input], &mut self.cache, Compute::seq(Precision::F32));
        Ok(())
    }
}

fn check_len(what: &'static str, expected: usize, found: usize) -> Result<(), SkillError> {
    if expected == found {
        Ok(())
    } else {
        Err(SkillError::Mismatch { what, expected: expected.to_string(), found: found.to_string() })
    }
}

/// The module as the high-level controller drives it: frozen, acting with its mean.
impl MotorPrimitives for PretrainedModule {
    fn obs_dim(&self) -> usize {
        PretrainedModule::obs_dim(self)
    }
    fn skill_dim(&self) -> usize {
        PretrainedModule::skill_dim(self)
    }
    fn action_dim(&self) -> usize {
        PretrainedModule::action_dim(self)
    }
    fn act(&mut self, s: &[f32], z: &[f32], action: &mut [f32]) -> Result<(), EnvError> {
        // Deterministic: the generator is never drawn from.
        let mut unused = ChaCha8Rng::seed_from_u64(0);
        PretrainedModule::act(self, s, z, true, &mut unused, action).map_err(|e| EnvError::Primitives(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::Preset;
    use crate::run::fault;
    use crate::skills::Pretrainer;

    /// A small untrained module: `seed` picks its weights, `episodes` what its manifest says.
    fn module(seed: u64, episodes: u64) -> PretrainedModule {
        let mut config = PretrainConfig::preset(Preset::Quick, Method::CmsPrl);
        config.sac.hidden_width = 16;
        config.discriminator_hidden = vec![16];
        config.run.seed = seed;
        let mut m = Pretrainer::new("cheetah", &config).unwrap().motor_primitives().unwrap();
        m.manifest.episodes = episodes;
        m
    }

    fn content(m: &PretrainedModule) -> (u64, Vec<u32>) {
        let mut bits: Vec<u32> = m.actor_params().iter().map(|v| v.to_bits()).collect();
        bits.extend(m.discriminator.as_ref().unwrap().learner().params().iter().map(|v| v.to_bits()));
        (m.manifest.episodes, bits)
    }

    fn listing(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> =
            fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        names
    }

    #[test]
    fn a_save_killed_between_any_two_file_operations_leaves_the_old_module_or_the_new_one_whole() {
        let (old, new) = (module(1, 10), module(2, 20));
        assert_ne!(content(&old), content(&new));
        let root = std::env::temp_dir().join(format!("cmsprl-unit-module-kill-{}", std::process::id()));
        let mut kills = 0;
        for k in 0.. {
            let dir = root.join(k.to_string());
            old.clone().save(&dir).unwrap();
            fault::kill_after(k);
            let result = new.clone().save(&dir);
            let killed = fault::disarm();
            let loaded = PretrainedModule::load(&dir).unwrap_or_else(|e| panic!("killed after {k} operations: {e}"));
            let found = content(&loaded);
            assert!(found == content(&old) || found == content(&new), "killed after {k} operations: a mixed module");
            if !killed {
                result.unwrap();
                assert_eq!(found, content(&new));
                break;
            }
            kills += 1;
            assert!(result.is_err() || found == content(&new), "a kill that did not end the save");
            // The next save completes and leaves only what its manifest names.
            let mut again = new.clone();
            again.save(&dir).unwrap();
            assert_eq!(listing(&dir), {
                let mut files = PretrainedModule::committed_files(&dir).unwrap().to_vec();
                files.sort();
                files
            });
            assert_eq!(content(&PretrainedModule::load(&dir).unwrap()), content(&new));
        }
        // Create, write, sync and rename of each of the two files, and the old tensor file's removal.
        assert!(kills >= 9, "only {kills} file operations in a save");
        fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn a_whole_tensor_file_under_another_ones_name_is_refused() {
        let root = std::env::temp_dir().join(format!("cmsprl-unit-module-swap-{}", std::process::id()));
        let (a, b) = (root.join("a"), root.join("b"));
        let (mut old, mut new) = (module(1, 10), module(2, 10));
        old.save(&a).unwrap();
        new.save(&b).unwrap();
        fs::copy(b.join(&new.manifest.tensor_file), a.join(&old.manifest.tensor_file)).unwrap();
        let err = PretrainedModule::load(&a).unwrap_err();
        assert!(
            matches!(err, SkillError::Checkpoint(CheckpointError::In { ref source, .. })
                if matches!(**source, CheckpointError::Inconsistent { .. })),
            "{err}"
        );
        assert!(err.to_string().contains(&old.manifest.tensor_file), "{err}");
        // The same module saved again has the same name, and the same digest as under the name
        // modules were saved under before names carried their content.
        let (c, legacy) = (root.join("c"), root.join("legacy"));
        let mut again = module(1, 10);
        again.save(&c).unwrap();
        assert_eq!(again.manifest.tensor_file, old.manifest.tensor_file);
        let mut renamed = module(1, 10);
        renamed.save(&legacy).unwrap();
        fs::rename(legacy.join(&renamed.manifest.tensor_file), legacy.join(ARTIFACT_TENSORS)).unwrap();
        renamed.manifest.tensor_file = ARTIFACT_TENSORS.into();
        let text = crate::run::seal_json(serde_json::to_value(&renamed.manifest).unwrap());
        fs::write(legacy.join(ARTIFACT_MANIFEST), text).unwrap();
        assert_eq!(content(&PretrainedModule::load(&legacy).unwrap()), content(&again));
        assert_eq!(PretrainedModule::digest(&legacy).unwrap(), PretrainedModule::digest(&c).unwrap());
        fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn a_module_saved_before_the_run_settings_block_loads_with_its_seed_and_its_digest() {
        let root = std::env::temp_dir().join(format!("cmsprl-unit-module-flat-{}", std::process::id()));
        let mut m = module(5, 10);
        m.save(&root).unwrap();
        // Rewritten as that build wrote it: the block's fields at the config's top level, the seed
        // only beside the config.
        let path = root.join(ARTIFACT_MANIFEST);
        let mut value: serde_json::Value = serde_json::from_slice(&fs::read(&path).unwrap()).unwrap();
        crate::run::unseal_json(&mut value).unwrap();
        let config = value["config"].as_object_mut().unwrap();
        let serde_json::Value::Object(run) = config.remove("run").unwrap() else { panic!("no block") };
        for (k, v) in run {
            if !["seed", "eval_every", "eval_episodes", "checkpoint_replay"].contains(&k.as_str()) {
                config.insert(k, v);
            }
        }
        fs::write(&path, crate::run::seal_json(value)).unwrap();
        let digest = PretrainedModule::digest(&root).unwrap();
        let loaded = PretrainedModule::load(&root).unwrap();
        assert_eq!(loaded.manifest.config, m.manifest.config, "the config as it was saved, seed 5 included");
        assert_eq!(content(&loaded), content(&m));
        // The digest is the file's content: unchanged by reading it, and not the new format's.
        assert_eq!(PretrainedModule::digest(&root).unwrap(), digest);
        // A manifest of this build whose config disagrees with its seed is a damaged file.
        fs::remove_dir_all(&root).unwrap();
        m.save(&root).unwrap();
        let mut value: serde_json::Value = serde_json::from_slice(&fs::read(&path).unwrap()).unwrap();
        crate::run::unseal_json(&mut value).unwrap();
        value["seed"] = 6.into();
        fs::write(&path, crate::run::seal_json(value)).unwrap();
        let Err(err) = PretrainedModule::load(&root) else { panic!("a module whose two seeds differ loaded") };
        assert!(err.to_string().contains("seed is 6, its config says 5"), "{err}");
        fs::remove_dir_all(&root).unwrap();
    }
}
