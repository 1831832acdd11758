//! The networks of both variants: output shapes, a loss that falls when fitting a tiny dataset,
//! sampling, and weights that round-trip through safetensors bit for bit.

use candle_core::{DType, Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarBuilder, VarMap};
use m4d_policy::model::blank_obs;
use m4d_policy::{ActionSpace, DiffusionConfig, DiffusionModel, Network, ObsBatch};

fn tiny(network: Network, action_space: ActionSpace, views: usize) -> DiffusionConfig {
    DiffusionConfig {
        network,
        action_space,
        views: ["wrist", "front", "rear"][..views].iter().map(|v| v.to_string()).collect(),
        crop_size: 24,
        image_size: 24,
        horizon: 8,
        obs_steps: 2,
        action_steps: 4,
        width: 32,
        encoder_layers: 1,
        denoiser_layers: 2,
        heads: 4,
        encoder_channels: vec![8, 16],
        groups: 4,
        diffusion_steps: 20,
        inference_steps: 5,
        ..DiffusionConfig::default()
    }
}

fn model(config: &DiffusionConfig) -> (VarMap, DiffusionModel) {
    config.validate().unwrap();
    let varmap = VarMap::new();
    let store = m4d_policy::init::SeededVarMap::new(varmap.clone(), 1);
    let model = DiffusionModel::new(config, store.builder(&Device::Cpu)).unwrap();
    (varmap, model)
}

#[test]
fn every_variant_predicts_noise_and_samples_of_the_action_shape() {
    let device = Device::Cpu;
    for (network, space, views) in [
        (Network::Transformer, ActionSpace::EeGoal, 3),
        (Network::Unet, ActionSpace::EeGoal, 3),
        (Network::Unet, ActionSpace::JointVelocity, 3),
        (Network::Unet, ActionSpace::JointVelocity, 1),
    ] {
        let config = tiny(network, space, views);
        let (_, model) = model(&config);
        let obs = blank_obs(&config, 3, &device).unwrap();
        let noisy = Tensor::randn(0f32, 1.0, (3, config.horizon, config.action_dim()), &device).unwrap();
        let steps = Tensor::new(&[0f32, 5.0, 19.0], &device).unwrap();
        let eps = model.predict_noise(&noisy, &steps, &model.condition(&obs).unwrap()).unwrap();
        assert_eq!(eps.dims(), &[3, config.horizon, config.action_dim()], "{network:?} {space:?} {views}");
        let sample = model.sample_ddim(&obs, &noisy).unwrap();
        assert_eq!(sample.dims(), noisy.dims());
        let values: Vec<f32> = sample.flatten_all().unwrap().to_vec1().unwrap();
        assert!(values.iter().all(|v| v.is_finite() && v.abs() <= 1.0 + 1e-5), "clipped to [-1, 1]");
    }
}

#[test]
fn every_weight_of_both_networks_receives_a_gradient() {
    // a fused op without a backward (as candle's `softmax_last_dim`) silently freezes the
    // weights before it: attention queries and keys, the vision keypoints
    let device = Device::Cpu;
    for network in [Network::Transformer, Network::Unet] {
        let config = tiny(network, ActionSpace::EeGoal, 2);
        let (varmap, model) = model(&config);
        let images = Tensor::rand(0f32, 1.0, (2, config.obs_steps, 2, 3, 24, 24), &device).unwrap();
        let proprio = Tensor::randn(0f32, 1.0, (2, config.obs_steps, config.proprio_dim), &device).unwrap();
        let obs = ObsBatch { images, proprio };
        let actions = Tensor::randn(0f32, 0.5, (2, config.horizon, config.action_dim()), &device).unwrap();
        let noise = Tensor::randn(0f32, 1.0, actions.dims(), &device).unwrap();
        let loss = model.loss(&obs, &actions, &[3, 11], &noise).unwrap();
        let grads = loss.backward().unwrap();
        for (name, var) in varmap.data().lock().unwrap().iter() {
            let grad = grads.get(var.as_tensor()).unwrap_or_else(|| panic!("{network:?}: no gradient for {name}"));
            let norm = grad.sqr().unwrap().sum_all().unwrap().to_scalar::<f32>().unwrap();
            assert!(norm > 0.0 && norm.is_finite(), "{network:?}: gradient of {name} is {norm}");
        }
    }
}

#[test]
fn the_loss_falls_on_a_tiny_dataset_and_weights_round_trip() {
    let device = Device::Cpu;
    let config = tiny(Network::Transformer, ActionSpace::JointVelocity, 1);
    let (varmap, model) = model(&config);
    // actions that depend on the proprioception: a ramp scaled by its first value
    let batch = 8;
    let proprio = Tensor::randn(0f32, 0.5, (batch, config.obs_steps, config.proprio_dim), &device).unwrap();
    let ramp = Tensor::arange(0u32, config.horizon as u32, &device).unwrap().to_dtype(DType::F32).unwrap();
    let ramp = ((ramp / config.horizon as f64).unwrap() - 0.5).unwrap().reshape((1, config.horizon, 1)).unwrap();
    let scale = proprio.narrow(1, 0, 1).unwrap().narrow(2, 0, 1).unwrap();
    let actions = ramp
        .broadcast_mul(&scale)
        .unwrap()
        .broadcast_as((batch, config.horizon, config.action_dim()))
        .unwrap()
        .contiguous()
        .unwrap();
    let obs = ObsBatch { images: blank_obs(&config, batch, &device).unwrap().images, proprio };
    let mut optimizer = AdamW::new(varmap.all_vars(), ParamsAdamW { lr: 3e-3, ..Default::default() }).unwrap();
    let steps: Vec<usize> = (0..batch).map(|k| (k * 7) % config.diffusion_steps).collect();
    let noise = Tensor::randn(0f32, 1.0, actions.dims(), &device).unwrap();
    let first = model.loss(&obs, &actions, &steps, &noise).unwrap().to_scalar::<f32>().unwrap();
    let mut last = first;
    for _ in 0..60 {
        let loss = model.loss(&obs, &actions, &steps, &noise).unwrap();
        optimizer.backward_step(&loss).unwrap();
        last = loss.to_scalar::<f32>().unwrap();
    }
    assert!(last < 0.5 * first, "loss {first} -> {last}");

    // save and load: the same weights, bit for bit, and the same predictions
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.safetensors");
    varmap.save(&path).unwrap();
    let mut loaded = VarMap::new();
    let vb = VarBuilder::from_varmap(&loaded, DType::F32, &device);
    let copy = DiffusionModel::new(&config, vb).unwrap();
    loaded.load(&path).unwrap();
    let condition = model.condition(&obs).unwrap();
    let t = Tensor::new(&[3f32; 8], &device).unwrap();
    let a: Vec<f32> = model.predict_noise(&actions, &t, &condition).unwrap().flatten_all().unwrap().to_vec1().unwrap();
    let b: Vec<f32> = copy
        .predict_noise(&actions, &t, &copy.condition(&obs).unwrap())
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap();
    assert_eq!(a, b);
    for (name, var) in varmap.data().lock().unwrap().iter() {
        let other = loaded.data().lock().unwrap()[name].as_tensor().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(var.as_tensor().flatten_all().unwrap().to_vec1::<f32>().unwrap(), other, "{name}");
    }
}

#[test]
fn micro_batched_gradients_equal_the_whole_batch_and_do_not_depend_on_the_thread_count() {
    use m4d_policy::train::micro_batch::{loss_and_gradients, micro_batch_size};
    let device = Device::Cpu;
    for network in [Network::Transformer, Network::Unet] {
        let config = tiny(network, ActionSpace::EeGoal, 2);
        let (varmap, model) = model(&config);
        let vars = varmap.all_vars();
        // three micro-batches, the last one short
        let size = micro_batch_size(35);
        let batch = 2 * size + 3;
        assert_eq!(micro_batch_size(batch), size);
        let images =
            Tensor::rand(0f32, 1.0, blank_obs(&config, batch, &device).unwrap().images.dims(), &device).unwrap();
        let proprio = Tensor::randn(0f32, 1.0, (batch, config.obs_steps, config.proprio_dim), &device).unwrap();
        let obs = ObsBatch { images, proprio };
        let shape = (batch, config.horizon, config.action_dim());
        let actions = Tensor::rand(-1f32, 1.0, shape, &device).unwrap();
        let noise = Tensor::randn(0f32, 1.0, shape, &device).unwrap();
        let steps: Vec<usize> = (0..batch).map(|i| (i * 7) % config.diffusion_steps).collect();

        let whole = model.loss(&obs, &actions, &steps, &noise).unwrap();
        let whole_grads = whole.backward().unwrap();
        let in_pool = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| loss_and_gradients(&model, &vars, &obs, &actions, &steps, &noise).unwrap())
        };
        let (loss, grads) = in_pool(1);
        let whole = whole.to_scalar::<f32>().unwrap();
        assert!((loss - whole).abs() < 1e-5 * whole.abs().max(1.0), "{network:?}: loss {loss} against {whole}");
        for var in &vars {
            let (ours, reference) = (grads.get(var).unwrap(), whole_grads.get(var).unwrap());
            let gap = (ours - reference).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
            assert!(gap < 1e-5, "{network:?}: a {:?} gradient differs by {gap}", var.dims());
        }
        let (loss_on_two, grads_on_two) = in_pool(2);
        assert_eq!(loss.to_bits(), loss_on_two.to_bits(), "{network:?}: the loss depends on the thread count");
        for var in &vars {
            let (a, b) = (grads.get(var).unwrap(), grads_on_two.get(var).unwrap());
            let (a, b): (Vec<f32>, Vec<f32>) =
                (a.flatten_all().unwrap().to_vec1().unwrap(), b.flatten_all().unwrap().to_vec1().unwrap());
            assert!(
                a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                "{network:?}: gradients depend on the thread count"
            );
        }
    }
}

/// Samples of a batch are the samples of its members one at a time, bit for bit (sweeps that
/// step envs in lockstep rest on it), at the shapes of the shipped configs: the transformer and
/// the U-Net, one and two observation steps, HoMeR's mode scalar.
#[test]
fn a_batch_samples_each_member_as_alone_bit_for_bit() {
    let device = Device::Cpu;
    let bits = |t: &Tensor| -> Vec<u32> {
        t.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().map(|v| v.to_bits()).collect()
    };
    for file in ["m4diffuser-pick-place.json", "dp-multi-remqp.json", "dp-single.json", "homer-dense.json"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs").join(file);
        let mut config: DiffusionConfig = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        config.inference_steps = 3;
        let (_, model) = model(&config);
        let batch = 5;
        let s = config.crop_size;
        let images = Tensor::rand(0f32, 1.0, (batch, config.obs_steps, config.views.len(), 3, s, s), &device).unwrap();
        let proprio = Tensor::randn(0f32, 1.0, (batch, config.obs_steps, config.proprio_dim), &device).unwrap();
        let noise = Tensor::randn(0f32, 1.0, (batch, config.horizon, config.action_dim()), &device).unwrap();
        let together =
            model.sample_ddim(&ObsBatch { images: images.clone(), proprio: proprio.clone() }, &noise).unwrap();
        let member = |t: &Tensor, k: usize| t.narrow(0, k, 1).unwrap().contiguous().unwrap();
        for k in 0..batch {
            let obs = ObsBatch { images: member(&images, k), proprio: member(&proprio, k) };
            let alone = model.sample_ddim(&obs, &member(&noise, k)).unwrap();
            assert_eq!(bits(&alone), bits(&member(&together, k)), "{file}, member {k}");
        }
    }
}
