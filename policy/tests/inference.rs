//! Policies acting together: each member's actions are those it takes alone, bit for bit, and
//! policies that do not share their weights are refused without losing their histories.

use std::path::Path;

use m4d_policy::{DiffusionPolicy, PolicyInput};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn shipped(name: &str) -> DiffusionPolicy {
    DiffusionPolicy::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../checkpoints").join(name)).unwrap()
}

/// A random observation of `policy`'s shape: images, and a TCP pose with a unit quaternion
/// first in the proprioception.
fn observation(policy: &DiffusionPolicy, rng: &mut ChaCha8Rng) -> (Vec<Vec<u8>>, Vec<f64>) {
    let c = policy.config();
    let images = c.views.iter().map(|_| (0..c.image_size * c.image_size * 3).map(|_| rng.random()).collect()).collect();
    let mut proprio: Vec<f64> = (0..c.proprio_dim).map(|_| rng.random_range(-0.5..0.5)).collect();
    proprio[3..7].copy_from_slice(&[1.0, 0.0, 0.0, 0.0]);
    (images, proprio)
}

fn input(observation: &(Vec<Vec<u8>>, Vec<f64>)) -> (Vec<&[u8]>, &[f64]) {
    (observation.0.iter().map(Vec::as_slice).collect(), &observation.1)
}

#[test]
fn policies_acting_together_take_the_actions_they_take_alone() {
    for name in ["m4diffuser", "dp-single"] {
        let first = shipped(name);
        let mut together = [first.share(), first.share(), first.share()];
        let mut alone = [shipped(name), shipped(name), shipped(name)];
        for (k, (a, b)) in together.iter_mut().zip(&mut alone).enumerate() {
            a.reset(40 + k as u64);
            b.reset(40 + k as u64);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        // more steps than a chunk holds, so that each policy plans several times
        for step in 0..(2 * first.config().action_steps + 1) {
            let observations: Vec<_> = (0..3).map(|_| observation(&first, &mut rng)).collect();
            let inputs: Vec<_> = observations.iter().map(input).collect();
            let inputs: Vec<PolicyInput> =
                inputs.iter().map(|(images, proprio)| PolicyInput { images, proprio }).collect();
            let mut members: Vec<&mut DiffusionPolicy> = together.iter_mut().collect();
            let actions = DiffusionPolicy::act_together(&mut members, &inputs).unwrap();
            for (k, policy) in alone.iter_mut().enumerate() {
                let own = policy.act(inputs[k]).unwrap();
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&actions[k]), bits(&own), "{name}: policy {k}, step {step}");
            }
        }
    }
}

#[test]
fn policies_of_other_weights_are_refused_and_keep_their_histories() {
    let (mut a, mut b) = (shipped("m4diffuser"), shipped("m4diffuser"));
    let mut fresh = shipped("m4diffuser");
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let obs = observation(&a, &mut rng);
    let (images, proprio) = input(&obs);
    let one = PolicyInput { images: &images, proprio };
    let refused = DiffusionPolicy::act_together(&mut [&mut a, &mut b], &[one, one]).unwrap_err().to_string();
    assert!(refused.contains("other weights") && refused.contains("share"), "{refused}");
    // nothing was observed: a's first action is a fresh policy's
    assert_eq!(a.act(one).unwrap(), fresh.act(one).unwrap());
    let short = PolicyInput { images: &images[..1], proprio };
    let mut c = a.share();
    assert!(DiffusionPolicy::act_together(&mut [&mut a, &mut c], &[one, short]).is_err());
    assert_eq!(a.act(one).unwrap(), fresh.act(one).unwrap(), "a refused batch observes nothing");
}
