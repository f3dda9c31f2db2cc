//! Leg kinematics in nalgebra: forward kinematics, Jacobian and damped-least-squares IK of one
//! six-joint leg, from the root (torso) frame to the foot frame, built from the [`Model`].

use nalgebra::{Isometry3, Matrix6, Unit, UnitQuaternion, Vector3, Vector6};

use crate::model::{Model, Side};

/// One leg as a serial chain, with everything copied out of the model so the per-step code does
/// not chase indices.
#[derive(Clone, Debug)]
pub struct LegChain {
    /// Model joint indices, root side first.
    pub joints: [usize; 6],
    origins: [Isometry3<f64>; 6],
    axes: [Unit<Vector3<f64>>; 6],
    /// Lower joint limits.
    pub lower: [f64; 6],
    /// Upper joint limits.
    pub upper: [f64; 6],
    /// Mass of each joint's child link.
    masses: [f64; 6],
    /// Centre of mass of each joint's child link, in that link's frame.
    coms: [Vector3<f64>; 6],
    /// Sole centre in the foot frame.
    pub sole: Vector3<f64>,
}

/// Joint frames of a chain evaluated at some angles.
#[derive(Clone, Copy, Debug)]
pub struct ChainFrames {
    /// Child-link frame of each joint, in the root frame.
    pub frames: [Isometry3<f64>; 6],
}

impl LegChain {
    /// The chain of one leg.
    pub fn new(model: &Model, side: Side) -> LegChain {
        let leg = &model.legs[side.index()];
        let j = leg.joints;
        let joint = |k: usize| &model.joints[j[k]];
        LegChain {
            joints: j,
            origins: std::array::from_fn(|k| joint(k).origin),
            axes: std::array::from_fn(|k| joint(k).axis),
            lower: std::array::from_fn(|k| joint(k).lower),
            upper: std::array::from_fn(|k| joint(k).upper),
            masses: std::array::from_fn(|k| model.links[joint(k).child].mass),
            coms: std::array::from_fn(|k| model.links[joint(k).child].com),
            sole: leg.sole_centre,
        }
    }

    /// Frames of all child links (the last is the foot) in the root frame.
    pub fn frames(&self, q: &[f64; 6]) -> ChainFrames {
        let mut t = Isometry3::identity();
        let frames = std::array::from_fn(|k| {
            t = t * self.origins[k] * UnitQuaternion::from_axis_angle(&self.axes[k], q[k]);
            t
        });
        ChainFrames { frames }
    }

    /// The foot frame in the root frame.
    pub fn foot(&self, q: &[f64; 6]) -> Isometry3<f64> {
        self.frames(q).frames[5]
    }

    /// Geometric Jacobian (rows: linear xyz, angular xyz; root frame) of the point `p` (root
    /// frame) rigidly attached to the foot.
    pub fn jacobian(&self, f: &ChainFrames, p: &Vector3<f64>) -> Matrix6<f64> {
        let mut jac = Matrix6::zeros();
        for k in 0..6 {
            let w = f.frames[k].rotation * self.axes[k].into_inner();
            let o = f.frames[k].translation.vector;
            let v = w.cross(&(p - o));
            jac.fixed_view_mut::<3, 1>(0, k).copy_from(&v);
            jac.fixed_view_mut::<3, 1>(3, k).copy_from(&w);
        }
        jac
    }

    /// Damped-least-squares IK: moves `q` (warm start in, solution out) so that the foot frame
    /// reaches `target` (root frame). Returns the remaining position error (m).
    pub fn solve(&self, target: &Isometry3<f64>, q: &mut [f64; 6], iterations: usize) -> f64 {
        self.solve_from(target, q, iterations, None)
    }

    /// [`LegChain::solve`], given `initial = self.frames(q)` for the warm start if the caller
    /// already has it (the balancer keeps the frames of last step's solution): the result is
    /// bit-identical, one forward-kinematics evaluation cheaper.
    pub fn solve_from(
        &self,
        target: &Isometry3<f64>,
        q: &mut [f64; 6],
        iterations: usize,
        mut initial: Option<ChainFrames>,
    ) -> f64 {
        // Small damping: the controller keeps the knee bent, far from the singularity.
        const LAMBDA2: f64 = 1e-6;
        let mut err = f64::INFINITY;
        for _ in 0..iterations {
            let f = initial.take().unwrap_or_else(|| self.frames(q));
            let cur = f.frames[5];
            let dp = target.translation.vector - cur.translation.vector;
            let dr = (target.rotation * cur.rotation.inverse()).scaled_axis();
            err = dp.norm();
            if err < 1e-9 && dr.norm() < 1e-8 {
                break;
            }
            let e = Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
            let jac = self.jacobian(&f, &cur.translation.vector);
            let a = jac * jac.transpose() + Matrix6::identity() * LAMBDA2;
            let Some(chol) = a.cholesky() else { break };
            let dq = jac.transpose() * chol.solve(&e);
            for k in 0..6 {
                q[k] += dq[k];
            }
        }
        err
    }

    /// Joint torques that hold the leg's own links against gravity `g` (root frame), i.e.
    /// what the motors must add for a swinging leg.
    pub fn gravity_torques(&self, f: &ChainFrames, g: &Vector3<f64>) -> [f64; 6] {
        std::array::from_fn(|k| {
            let w = f.frames[k].rotation * self.axes[k].into_inner();
            let o = f.frames[k].translation.vector;
            let mut moment = Vector3::zeros();
            for d in k..6 {
                let c = f.frames[d] * nalgebra::Point3::from(self.coms[d]);
                moment += (c.coords - o).cross(&(g * self.masses[d]));
            }
            // Gravity's torque about the axis; the motor supplies the opposite.
            -w.dot(&moment)
        })
    }

    /// Joint torques with which the leg supports a force `force` (root frame) pushing up on the
    /// foot at point `p` (root frame): τ = −Jᵀ F.
    pub fn support_torques(
        &self,
        f: &ChainFrames,
        p: &Vector3<f64>,
        force: &Vector3<f64>,
    ) -> [f64; 6] {
        let jac = self.jacobian(f, p);
        let mut tau = [0.0; 6];
        for k in 0..6 {
            tau[k] = -(jac[(0, k)] * force.x + jac[(1, k)] * force.y + jac[(2, k)] * force.z);
        }
        tau
    }
}
