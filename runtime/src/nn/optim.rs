//! Adam (Kingma & Ba 2015) with optional decoupled weight decay (AdamW, Loshchilov & Hutter
//! 2019). Global-norm clipping lives on [`Gradients::clip_global_norm`](super::Gradients);
//! a PPO update applies it before the step ([`crate::rl::step`]).
//!
//! Invariant: `m[i]` and `v[i]` have the shape of parameter `i`; a step checks the store and
//! the gradients against them, and checks the gradients are finite, before changing anything,
//! so a refused step leaves parameters and moments as they were.

use super::{Gradients, Matrix, NnError, ParamStore};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdamConfig {
    pub lr: f32,
    pub beta1: f32,
    pub beta2: f32,
    pub eps: f32,
    /// Decoupled decay: each step multiplies every parameter by `1 - lr * weight_decay`.
    pub weight_decay: f32,
}

impl Default for AdamConfig {
    fn default() -> Self {
        Self {
            lr: 3e-4,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.0,
        }
    }
}

#[derive(Clone, Debug)]
pub struct Adam {
    config: AdamConfig,
    t: u64,
    m: Vec<Matrix>,
    v: Vec<Matrix>,
}

impl Adam {
    /// Zero moments for every parameter of `store`.
    pub fn new(config: AdamConfig, store: &ParamStore) -> Self {
        let zeros = || {
            store
                .ids()
                .map(|id| {
                    let (r, c) = store.value(id).shape();
                    Matrix::zeros(r, c)
                })
                .collect::<Vec<_>>()
        };
        Self {
            config,
            t: 0,
            m: zeros(),
            v: zeros(),
        }
    }

    /// Restores a saved state (see [`Adam::state`]); `m` and `v` must pair up in shape.
    pub fn from_state(
        config: AdamConfig,
        t: u64,
        m: Vec<Matrix>,
        v: Vec<Matrix>,
    ) -> Result<Self, NnError> {
        if m.len() != v.len() {
            return Err(NnError::Shape {
                op: "Adam::from_state",
                expected: format!("{} second moments", m.len()),
                found: format!("{}", v.len()),
            });
        }
        if let Some((a, b)) = m.iter().zip(&v).find(|(a, b)| a.shape() != b.shape()) {
            return Err(NnError::Shape {
                op: "Adam::from_state",
                expected: format!("second moment {:?}", a.shape()),
                found: format!("{:?}", b.shape()),
            });
        }
        Ok(Self { config, t, m, v })
    }

    /// `(steps taken, first moments, second moments)`, in parameter order.
    pub fn state(&self) -> (u64, &[Matrix], &[Matrix]) {
        (self.t, &self.m, &self.v)
    }

    pub fn config(&self) -> &AdamConfig {
        &self.config
    }

    /// Changes the learning rate (for a schedule); the moments are kept.
    pub fn set_lr(&mut self, lr: f32) {
        self.config.lr = lr;
    }

    /// One update of every parameter from `grads`.
    pub fn step(&mut self, store: &mut ParamStore, grads: &Gradients) -> Result<(), NnError> {
        self.check(store, grads)?;
        self.t += 1;
        let AdamConfig {
            lr,
            beta1,
            beta2,
            eps,
            weight_decay,
        } = self.config;
        let t = self.t as f64;
        let correction1 = (1.0 - f64::from(beta1).powf(t)) as f32;
        let correction2 = (1.0 - f64::from(beta2).powf(t)) as f32;
        let decay = 1.0 - lr * weight_decay;
        for (i, id) in store.ids().collect::<Vec<_>>().into_iter().enumerate() {
            let p = store.value_mut(id);
            let g = grads.get(id);
            let m = &mut self.m[i];
            let v = &mut self.v[i];
            for (((p, &g), m), v) in p
                .iter_mut()
                .zip(g.iter())
                .zip(m.iter_mut())
                .zip(v.iter_mut())
            {
                *m = beta1 * *m + (1.0 - beta1) * g;
                *v = beta2 * *v + (1.0 - beta2) * g * g;
                let m_hat = *m / correction1;
                let v_hat = *v / correction2;
                *p = *p * decay - lr * m_hat / (v_hat.sqrt() + eps);
            }
        }
        Ok(())
    }

    fn check(&self, store: &ParamStore, grads: &Gradients) -> Result<(), NnError> {
        if store.len() != self.m.len() || grads.len() != self.m.len() {
            return Err(NnError::Shape {
                op: "Adam::step",
                expected: format!("{} parameters and gradients", self.m.len()),
                found: format!("{} parameters, {} gradients", store.len(), grads.len()),
            });
        }
        for (id, m) in store.ids().zip(&self.m) {
            for found in [store.value(id).shape(), grads.get(id).shape()] {
                if found != m.shape() {
                    return Err(NnError::Shape {
                        op: "Adam::step",
                        expected: format!("{} {:?}", store.name(id), m.shape()),
                        found: format!("{found:?}"),
                    });
                }
            }
            if let Some(&value) = grads.get(id).iter().find(|x| !x.is_finite()) {
                return Err(NnError::NonFinite {
                    context: "Adam::step gradient",
                    value,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::{Init, SplitMix64, Tape};

    fn store_with(values: &[(&str, Matrix)]) -> ParamStore {
        let mut store = ParamStore::new();
        for (name, m) in values {
            store.add(*name, m.clone()).unwrap();
        }
        store
    }

    #[test]
    fn first_step_is_lr_times_sign() {
        let mut store = store_with(&[("w", Matrix::from_column_slice(1, 3, &[1.0, 2.0, 3.0]))]);
        let mut grads = Gradients::zeros(&store);
        let id = store.get("w").unwrap();
        grads.get_mut(id).copy_from_slice(&[0.5, -4.0, 1e-3]);
        let config = AdamConfig {
            lr: 0.1,
            ..AdamConfig::default()
        };
        let mut adam = Adam::new(config, &store);
        adam.step(&mut store, &grads).unwrap();
        let w = store.value(id);
        for (got, want) in w.iter().zip([0.9, 2.1, 2.9]) {
            assert!((got - want).abs() < 1e-5, "{got} vs {want}");
        }
    }

    fn quadratic_loss_and_grads(store: &ParamStore, x: &Matrix, y: &Matrix) -> (f32, Gradients) {
        let mut tape = Tape::new(store);
        let w = tape.param(store.get("w").unwrap());
        let x = tape.constant(x.clone());
        let y = tape.constant(y.clone());
        let wx = tape.matmul(w, x).unwrap();
        let diff = tape.sub(wx, y).unwrap();
        let sq = tape.square(diff).unwrap();
        let loss = tape.mean(sq).unwrap();
        let value = tape.value(loss)[0];
        (value, tape.backward(loss).unwrap())
    }

    #[test]
    fn minimizes_a_least_squares_quadratic() {
        let mut rng = SplitMix64::new(3);
        let x = Init::uniform(4, 16, 1.0, &mut rng);
        let target = Init::uniform(3, 4, 1.0, &mut rng);
        let y = &target * &x;
        let mut store = store_with(&[("w", Matrix::zeros(3, 4))]);
        let config = AdamConfig {
            lr: 0.02,
            ..AdamConfig::default()
        };
        let mut adam = Adam::new(config, &store);
        let (first, _) = quadratic_loss_and_grads(&store, &x, &y);
        for _ in 0..1500 {
            let (_, grads) = quadratic_loss_and_grads(&store, &x, &y);
            adam.step(&mut store, &grads).unwrap();
        }
        let (last, _) = quadratic_loss_and_grads(&store, &x, &y);
        assert!(last < 1e-6 * first.max(1.0), "loss {first} -> {last}");
    }

    #[test]
    fn state_round_trip_continues_identically() {
        let mut rng = SplitMix64::new(5);
        let mut store = store_with(&[("w", Init::uniform(2, 2, 1.0, &mut rng))]);
        let mut grads = Gradients::zeros(&store);
        let id = store.get("w").unwrap();
        grads.get_mut(id).copy_from_slice(&[0.3, -0.2, 0.1, 0.7]);
        let config = AdamConfig {
            weight_decay: 0.01,
            ..AdamConfig::default()
        };
        let mut adam = Adam::new(config, &store);
        adam.step(&mut store, &grads).unwrap();
        let (t, m, v) = adam.state();
        let mut restored = Adam::from_state(config, t, m.to_vec(), v.to_vec()).unwrap();
        let mut other = store.clone();
        adam.step(&mut store, &grads).unwrap();
        restored.step(&mut other, &grads).unwrap();
        assert_eq!(store.value(id), other.value(id));
        assert_eq!(adam.state().0, 2);
    }

    #[test]
    fn refuses_bad_state_and_gradients() {
        let mut store = store_with(&[("w", Matrix::zeros(2, 2))]);
        assert!(matches!(
            Adam::from_state(AdamConfig::default(), 0, vec![Matrix::zeros(2, 2)], vec![]),
            Err(NnError::Shape { .. })
        ));
        let mut adam = Adam::from_state(
            AdamConfig::default(),
            0,
            vec![Matrix::zeros(1, 2)],
            vec![Matrix::zeros(1, 2)],
        )
        .unwrap();
        let grads = Gradients::zeros(&store);
        assert!(matches!(
            adam.step(&mut store, &grads),
            Err(NnError::Shape { .. })
        ));
        let mut adam = Adam::new(AdamConfig::default(), &store);
        let mut grads = Gradients::zeros(&store);
        grads.get_mut(store.get("w").unwrap())[(0, 1)] = f32::NAN;
        assert!(matches!(
            adam.step(&mut store, &grads),
            Err(NnError::NonFinite { .. })
        ));
        assert_eq!(adam.state().0, 0);
        assert_eq!(store.value(store.get("w").unwrap()), &Matrix::zeros(2, 2));
    }
}
