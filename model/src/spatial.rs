//! Spatial algebra in Pinocchio's conventions (Featherstone, *Rigid Body Dynamics Algorithms*,
//! 2008, ch. 2; Carpentier et al., "The Pinocchio C++ library", SII 2019): spatial vectors are
//! `[linear; angular]`, a placement `aMb` maps coordinates in frame b to frame a.

use nalgebra::{Matrix3, Vector3};

/// Skew-symmetric matrix `[v]x` with `[v]x w = v x w`.
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// A rigid placement `aMb = (R, p)`: a point `x_b` in frame b is `R x_b + p` in frame a
/// (Featherstone's Plücker transform `aXb` acting on motions; Pinocchio `SE3`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Se3 {
    /// Rotation `aRb`.
    pub rotation: Matrix3<f64>,
    /// Origin of b expressed in a.
    pub translation: Vector3<f64>,
}

impl Default for Se3 {
    fn default() -> Self {
        Self::identity()
    }
}

impl Se3 {
    /// The identity placement.
    pub fn identity() -> Self {
        Self {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// Placement from a rotation and translation.
    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// Composition `aMc = aMb * bMc`.
    #[inline]
    pub fn mul(&self, other: &Se3) -> Se3 {
        Se3 {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }

    /// Inverse placement `bMa`.
    #[inline]
    pub fn inverse(&self) -> Se3 {
        let rt = self.rotation.transpose();
        Se3 {
            rotation: rt,
            translation: -(rt * self.translation),
        }
    }

    /// Maps a point given in b to a.
    #[inline]
    pub fn act_point(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * x + self.translation
    }

    /// Motion in b -> motion in a: `(R v + p x R w, R w)`.
    #[inline]
    pub fn act_motion(&self, m: &Motion) -> Motion {
        let w = self.rotation * m.angular;
        Motion {
            linear: self.rotation * m.linear + self.translation.cross(&w),
            angular: w,
        }
    }

    /// Motion in a -> motion in b: `(R^T (v - p x w), R^T w)`.
    #[inline]
    pub fn act_inv_motion(&self, m: &Motion) -> Motion {
        let rt = self.rotation.transpose();
        Motion {
            linear: rt * (m.linear - self.translation.cross(&m.angular)),
            angular: rt * m.angular,
        }
    }

    /// Force in b -> force in a: `(R f, R n + p x R f)`.
    #[inline]
    pub fn act_force(&self, f: &Force) -> Force {
        let lin = self.rotation * f.linear;
        Force {
            linear: lin,
            angular: self.rotation * f.angular + self.translation.cross(&lin),
        }
    }

    /// Inertia in b -> inertia in a: `(m, R c + p, R I_c R^T)`.
    #[inline]
    pub fn act_inertia(&self, y: &Inertia) -> Inertia {
        Inertia {
            mass: y.mass,
            lever: self.act_point(&y.lever),
            rotational: self.rotation * y.rotational * self.rotation.transpose(),
        }
    }
}

/// A spatial motion (twist or spatial acceleration): linear part at the frame origin, angular part.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    /// Linear velocity of the point at the frame origin.
    pub linear: Vector3<f64>,
    /// Angular velocity.
    pub angular: Vector3<f64>,
}

impl Motion {
    /// The zero motion.
    pub fn zero() -> Self {
        Self::default()
    }

    /// Motion from its parts.
    pub fn new(linear: Vector3<f64>, angular: Vector3<f64>) -> Self {
        Self { linear, angular }
    }

    /// Spatial cross product on motions `self x m` (Featherstone eq. 2.31).
    #[inline]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            linear: self.angular.cross(&m.linear) + self.linear.cross(&m.angular),
            angular: self.angular.cross(&m.angular),
        }
    }

    /// Dual cross product on forces `self x* f` (Featherstone eq. 2.32).
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            linear: self.angular.cross(&f.linear),
            angular: self.angular.cross(&f.angular) + self.linear.cross(&f.linear),
        }
    }

    /// Sum of two motions.
    #[inline]
    pub fn add(&self, o: &Motion) -> Motion {
        Motion {
            linear: self.linear + o.linear,
            angular: self.angular + o.angular,
        }
    }
}

/// A spatial force (wrench): force and moment about the frame origin.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force {
    /// Force.
    pub linear: Vector3<f64>,
    /// Moment about the frame origin.
    pub angular: Vector3<f64>,
}

impl Force {
    /// The zero force.
    pub fn zero() -> Self {
        Self::default()
    }

    /// Sum of two forces.
    #[inline]
    pub fn add(&self, o: &Force) -> Force {
        Force {
            linear: self.linear + o.linear,
            angular: self.angular + o.angular,
        }
    }
}

/// Spatial inertia of a rigid body: mass, centre of mass (lever) and rotational inertia about the
/// centre of mass, all in the body frame (Featherstone eq. 2.63; Pinocchio `Inertia`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inertia {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub lever: Vector3<f64>,
    /// Rotational inertia about the centre of mass (kg m^2).
    pub rotational: Matrix3<f64>,
}

impl Inertia {
    /// The zero inertia.
    pub fn zero() -> Self {
        Self::default()
    }

    /// `I v`: the momentum of the body moving with twist `v`
    /// (`f = m (v - c x w)`, `n = I_c w + c x f`).
    #[inline]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        let f = self.mass * (v.linear - self.lever.cross(&v.angular));
        Force {
            linear: f,
            angular: self.rotational * v.angular + self.lever.cross(&f),
        }
    }

    /// Sum of two inertias expressed in the same frame (parallel-axis theorem).
    #[inline]
    pub fn add(&self, o: &Inertia) -> Inertia {
        let mass = self.mass + o.mass;
        if mass <= 0.0 {
            return Inertia {
                mass,
                lever: Vector3::zeros(),
                rotational: self.rotational + o.rotational,
            };
        }
        let lever = (self.mass * self.lever + o.mass * o.lever) / mass;
        let d = self.lever - o.lever;
        let sd = skew(&d);
        Inertia {
            mass,
            lever,
            rotational: self.rotational + o.rotational - (self.mass * o.mass / mass) * sd * sd,
        }
    }

    /// Rotational inertia about the frame origin: `I_c - m [c]x^2`.
    pub fn rotational_at_origin(&self) -> Matrix3<f64> {
        let sc = skew(&self.lever);
        self.rotational - self.mass * sc * sc
    }

    /// The 6x6 matrix `[[m I, -m[c]x], [m[c]x, I_c - m[c]x^2]]` acting on `[v; w]`.
    pub fn matrix(&self) -> nalgebra::Matrix6<f64> {
        let mut out = nalgebra::Matrix6::zeros();
        let sc = skew(&self.lever);
        out.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * self.mass));
        out.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-self.mass * sc));
        out.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(self.mass * sc));
        out.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&self.rotational_at_origin());
        out
    }
}

/// Rotation matrix from URDF roll-pitch-yaw (`Rz(y) Ry(p) Rx(r)`).
pub fn rpy_to_matrix(r: f64, p: f64, y: f64) -> Matrix3<f64> {
    *nalgebra::Rotation3::from_euler_angles(r, p, y).matrix()
}
