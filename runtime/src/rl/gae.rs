//! Generalized advantage estimation (Schulman et al. 2016) over one episode's rewards and
//! value estimates: the advantages PPO weighs its ratios by, and the returns its value head
//! learns.
//!
//! `delta_t = r_t + gamma * V(s_{t+1}) - V(s_t)` and `A_t = sum_k (gamma * lambda)^k *
//! delta_{t+k}`, computed backwards; `R_t = A_t + V(s_t)`. The state after the last step is
//! worth nothing when the episode reached an end of its own (the goal or a dead end), and is
//! bootstrapped by `bootstrap` (its value estimate) when the step limit cut it off.
//!
//! Rationale: a cut-off episode is not a failure of the state it stopped in; treating it as
//! terminal would teach the value head that states far from the goal are worth zero.

/// Advantages and returns of one episode whose step `t` is `(r_t, V(s_t))`; `bootstrap` is
/// `V` of the state after the last step, `None` if that state ended the episode by itself.
/// Both outputs have one entry a step.
pub fn advantages(
    steps: &[(f32, f32)],
    bootstrap: Option<f32>,
    gamma: f32,
    lambda: f32,
) -> (Vec<f32>, Vec<f32>) {
    let mut adv = vec![0.0f32; steps.len()];
    let mut next_value = bootstrap.unwrap_or(0.0);
    let mut running = 0.0f32;
    for (t, &(reward, value)) in steps.iter().enumerate().rev() {
        let delta = reward + gamma * next_value - value;
        running = delta + gamma * lambda * running;
        adv[t] = running;
        next_value = value;
    }
    let returns = adv.iter().zip(steps).map(|(a, (_, v))| a + v).collect();
    (adv, returns)
}

#[cfg(test)]
mod tests {
    use super::advantages;

    fn close(a: &[f32], b: &[f32]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5)
    }

    #[test]
    fn lambda_one_gives_discounted_returns_and_lambda_zero_one_step_errors() {
        let steps = [(0.0, 1.0), (-0.1, 2.0), (10.0, 3.0)];
        let (adv, ret) = advantages(&steps, None, 0.9, 1.0);
        let g2 = 10.0;
        let g1 = -0.1 + 0.9 * g2;
        let g0 = 0.0 + 0.9 * g1;
        assert!(close(&ret, &[g0, g1, g2]), "{ret:?}");
        assert!(close(&adv, &[g0 - 1.0, g1 - 2.0, g2 - 3.0]), "{adv:?}");
        let (adv, _) = advantages(&steps, None, 0.9, 0.0);
        let deltas = [0.0 + 0.9 * 2.0 - 1.0, -0.1 + 0.9 * 3.0 - 2.0, 10.0 - 3.0];
        assert!(close(&adv, &deltas), "{adv:?}");
    }

    #[test]
    fn a_cut_off_episode_is_bootstrapped_by_the_value_after_it() {
        let (end, _) = advantages(&[(0.0, 1.0)], None, 0.99, 0.95);
        let (cut, ret) = advantages(&[(0.0, 1.0)], Some(5.0), 0.99, 0.95);
        assert!(close(&end, &[-1.0]));
        assert!(close(&cut, &[0.99 * 5.0 - 1.0]));
        assert!(close(&ret, &[0.99 * 5.0]));
        assert_eq!(advantages(&[], None, 0.99, 0.95), (vec![], vec![]));
    }
}
