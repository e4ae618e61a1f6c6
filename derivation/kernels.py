"""CasADi kernels of one substructure, mapped over the n substructures of a tether.

Notation (``docs/coordinates.md``): a substructure's inertial/elastic local vector is
x = [p, a] (b = 12 + n_a entries) with the frame section p = [r, u, v, w] (m, -, -, -) and the
modal amplitudes a (m or rad, the static ones first); its constraint local vector is
y = [p, a, p_end] (b + 12). A = [u v w] is the frame's rotation, ȳ = [0, y, 0].

Kinematics (MODEL.md §2, eq. 1-2): r(y) = r + A (ȳ + S(y) a). Inertia (§4): the m+1 nodes of the
linear finite elements move with v_j = B_j(x) ẋ (eq. 13, 15, 16), B_j = ∂r_j/∂x, so

    T_FEM = ½ ẋᵀ Bᵀ M_FEM B ẋ    (eq. 17-18),

plus, with rotary inertia, the section's polar inertia ρJ spinning at
ω_s(y) = ½(u·ẇ − w·u̇) + Θ(y)·ȧ:  T_rot = ½ ρJ ∫₀ˡ ω_s² dy, integrated exactly from l, ∫Θ dy and
∫ΘᵀΘ dy. The quadratic-velocity force is Lagrange's, Q_v = ∂T/∂x − (∂²T/∂ẋ∂x) ẋ: for the
FEM part it is −Bᵀ M_FEM Ḃ ẋ (eq. 19), exact because B is the Jacobian of the nodal positions,
written out since it is far smaller than its automatic derivative; for the rotary part it
is taken by automatic differentiation of T_rot. The FEM part's products (M = Bᵀ M_FEM B,
B z, Bᵀ g) and its Jacobians (∂Q_v/∂x, ∂Q_v/∂ẋ, ∂(M ẍ)/∂x) are formed in closed form, B being
affine in a and in A, with the sums over the nodes taken once on the constants
(:func:`nodal_product`): the kernels a time step evaluates are a quarter of the size of
their automatic derivatives. Elastic force Q_e = −K (a − a0) (eq. 6-7),
damping Q_d = −C ȧ (eq. 20 or Kelvin–Voigt), distributed load Q_f = ∫ (∂r/∂x)ᵀ f dy for a
uniform global f (eq. 21).

:func:`load_kernels` is the one entry point. A warm load reads the compiled libraries and the
stored arrays from the cache and does not import SymPy; only a miss derives the modal basis.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import TYPE_CHECKING, Literal

import casadi as ca
import numpy as np

from derivation.codegen import CompileOptions, LibraryRecord, cache_key, load_or_build

if TYPE_CHECKING:
    from derivation.basis import ModalBasis
    from derivation.parameters import ModeCounts, SubstructureProperties

#: number of natural coordinates of one section, [r, u, v, w]
SECTION_SIZE = 12

#: kernel names, in the order of docs/coordinates.md ("Kernel interface")
KERNEL_NAMES = (
    "mass",
    "mass_product_jacobian",
    "forces",
    "inertial",
    "elastic",
    "damping",
    "load",
    "constraints",
    "constraint_terms",
    "constraint_hessian",
    "kinetic_energy",
    "strain_energy",
    "centreline",
    "newton",
    "tangent",
)

DampingLaw = Literal["modal", "kelvin-voigt", "none"]

#: Gauss–Legendre points per substructure of the run-time integrals over y (the initial arc's
#: modal projection, settether.model.initial): exact for polynomials of degree 47; the modes'
#: hyperbolic and trigonometric parts (β l ≲ 11 for the second clamped mode) and the arc's
#: cos κy, sin κy are resolved to round-off
QUADRATURE_POINTS = 24


@dataclass(frozen=True, kw_only=True)
class KernelConfig:
    """Everything that defines one set of substructure kernels."""

    #: geometry and material data of one substructure (SI)
    props: SubstructureProperties
    #: numbers of dynamic modes
    modes: ModeCounts
    #: number m of linear finite elements of the velocity interpolation (MODEL.md §4)
    n_fe: int = 10
    #: number n of substructures the kernels are mapped over
    n_substructures: int = 1
    #: include the sections' polar rotary inertia ρJ (MODEL.md §4)
    rotary_inertia: bool = True
    #: internal damping law (MODEL.md §3)
    damping_law: DampingLaw = "modal"
    #: modal damping ratio ξ (-) for "modal", β (s) for "kelvin-voigt", ignored for "none"
    damping_value: float = 0.05
    #: number of equally spaced centreline stations per substructure, ends included
    n_plot: int = 11

    def __post_init__(self) -> None:
        if self.n_fe < 1 or self.n_substructures < 1 or self.n_plot < 2:
            raise ValueError("need n_fe >= 1, n_substructures >= 1 and n_plot >= 2")
        if self.damping_law not in ("modal", "kelvin-voigt", "none"):
            raise ValueError(f"unknown damping law {self.damping_law!r}")

    def key_parts(self) -> dict[str, object]:
        """What of this configuration changes the generated code (n is applied at load)."""
        return {
            "props": asdict(self.props),
            "modes": asdict(self.modes),
            "n_fe": self.n_fe,
            "rotary_inertia": self.rotary_inertia,
            "damping_law": self.damping_law,
            "damping_value": self.damping_value if self.damping_law != "none" else 0.0,
            "n_plot": self.n_plot,
        }


@dataclass(frozen=True, kw_only=True, eq=False)
class KernelData:
    """The numeric arrays of the modal basis that the kernels are built from (SI)."""

    #: substructure length l, m
    length: float
    #: polar rotary inertia per unit length ρJ, kg·m; zero without rotary inertia
    rho_J: float
    #: node coordinates y_j, (m+1,), m
    node_y: np.ndarray
    #: modes at the nodes, (m+1, 3, n_a): u_f(y_j) = node_shapes[j] @ a, frame components
    node_shapes: np.ndarray
    #: scalar linear-element mass matrix, (m+1, m+1), kg (⊗ I₃ implied)
    fe_mass: np.ndarray
    #: modal stiffness K, (n_a, n_a) (eq. 7)
    stiffness: np.ndarray
    #: modal damping matrix C, (n_a, n_a) (eq. 20)
    damping: np.ndarray
    #: ∫₀ˡ Θ dy, (n_a,), m
    twist_integral: np.ndarray
    #: ∫₀ˡ ΘᵀΘ dy, (n_a, n_a), m
    twist_gram: np.ndarray
    #: ∫₀ˡ S dy, (3, n_a), m
    load_integral: np.ndarray
    #: ∫₀ˡ ȳ dy, (3,), m²
    frame_load_integral: np.ndarray
    #: Gauss–Legendre points y_g (:data:`QUADRATURE_POINTS`) and weights on [0, l], m and m
    quadrature_y: np.ndarray
    quadrature_weights: np.ndarray
    #: modes at the quadrature points, (QUADRATURE_POINTS, 3, n_a)
    quadrature_shapes: np.ndarray
    #: modes at the plot stations, (n_plot, 3, n_a)
    plot_shapes: np.ndarray
    #: plot stations y_k, (n_plot,), m
    plot_y: np.ndarray

    @property
    def n_amplitudes(self) -> int:
        """n_a, amplitudes per substructure."""
        return self.stiffness.shape[0]

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Field name -> array, for the cache."""
        return {f.name: np.asarray(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> KernelData:
        """Inverse of :meth:`to_arrays`."""
        values = {f.name: arrays[f.name] for f in fields(cls)}
        values["length"] = float(values["length"])
        values["rho_J"] = float(values["rho_J"])
        return cls(**values)


@dataclass(frozen=True, kw_only=True, eq=False)
class Kernels:
    """The kernels of one configuration, each mapped over its n substructures.

    Every Function takes its inputs stacked as columns (``x`` is b×n) and concatenates matrix
    outputs horizontally (``M`` is b×(b·n)); names as in docs/coordinates.md. Call by keyword,
    e.g. ``kernels.inertial(x=X, xd=XD)["Qv"]``, or positionally.
    """

    config: KernelConfig
    #: the numeric basis data the kernels were built from
    data: KernelData
    mass: ca.Function
    mass_product_jacobian: ca.Function
    forces: ca.Function
    inertial: ca.Function
    elastic: ca.Function
    damping: ca.Function
    load: ca.Function
    constraints: ca.Function
    constraint_terms: ca.Function
    constraint_hessian: ca.Function
    kinetic_energy: ca.Function
    strain_energy: ca.Function
    centreline: ca.Function
    newton: ca.Function
    tangent: ca.Function
    #: cache key ("" for the uncompiled fallback)
    key: str
    #: True for compiled C, False for the SX fallback
    compiled: bool
    #: kernel name -> compiled library record (empty for the fallback)
    records: dict[str, LibraryRecord]
    #: True when this load reused the cache
    reused: bool
    _numeric: dict[str, NumericFunction] = field(default_factory=dict, repr=False)

    @property
    def n_amplitudes(self) -> int:
        """n_a, amplitudes per substructure."""
        return self.data.n_amplitudes

    def evaluate(self, name: str, **inputs: np.ndarray) -> dict[str, np.ndarray]:
        """Evaluate kernel ``name`` on NumPy arrays through preallocated buffers.

        The fast path: it skips CasADi's argument conversion (≈ 0.1–1 ms per call). Inputs
        by name, shaped as the mapped Function's (e.g. ``x`` b×n); returns fresh arrays.
        """
        return self.numeric(name)(**inputs)

    def numeric(self, name: str) -> NumericFunction:
        """The :class:`NumericFunction` of kernel ``name`` (built once, then kept)."""
        numeric = self._numeric.get(name)
        if numeric is None:
            numeric = NumericFunction(getattr(self, name))
            self._numeric[name] = numeric
        return numeric

    @property
    def block_size(self) -> int:
        """b = 12 + n_a, length of a substructure's local vector x."""
        return SECTION_SIZE + self.data.n_amplitudes


class NumericFunction:
    """A casadi Function with dense inputs and outputs, evaluated on NumPy buffers."""

    def __init__(self, function: ca.Function) -> None:
        self.function = function
        self._in_shapes = {function.name_in(i): function.size_in(i) for i in range(function.n_in())}
        self._out_shapes = [function.size_out(i) for i in range(function.n_out())]
        self._names_out = function.name_out()
        self._inputs = [np.zeros(int(np.prod(shape))) for shape in self._in_shapes.values()]
        self._outputs = [np.zeros(int(np.prod(shape))) for shape in self._out_shapes]
        if any(function.nnz_out(i) != o.size for i, o in enumerate(self._outputs)):
            raise ValueError(f"{function.name()}: outputs must be dense")
        self._buffer, self._evaluate = function.buffer()
        for i, array in enumerate(self._inputs):
            self._buffer.set_arg(i, memoryview(array))
        for i, array in enumerate(self._outputs):
            self._buffer.set_res(i, memoryview(array))
        # the same buffers as 2-D arrays in CasADi's column-major layout (for :meth:`into`)
        self._input_views = [
            array.reshape(shape[::-1]).T for array, shape in zip(
                self._inputs, self._in_shapes.values(), strict=True
            )
        ]  # fmt: skip
        self._output_views = [
            array.reshape(shape[::-1]).T
            for array, shape in zip(self._outputs, self._out_shapes, strict=True)
        ]

    def into(self, *inputs: np.ndarray) -> list[np.ndarray]:
        """The time-stepping fast path: positional inputs, broadcast into the input buffers
        (e.g. one (3, 1) column to every substructure's), and the outputs returned as 2-D
        *views* of the output buffers, overwritten by the next call: consume or copy them at
        once."""
        for view, value in zip(self._input_views, inputs, strict=True):
            view[...] = value
        self._evaluate()
        if self._buffer.ret() != 0:
            raise RuntimeError(f"{self.function.name()} failed with code {self._buffer.ret()}")
        return self._output_views

    def __call__(self, **inputs: np.ndarray) -> dict[str, np.ndarray]:
        if inputs.keys() != self._in_shapes.keys():
            raise TypeError(f"{self.function.name()} takes {list(self._in_shapes)}")
        for (name, shape), target in zip(self._in_shapes.items(), self._inputs, strict=True):
            value = np.asarray(inputs[name], dtype=float)
            if value.shape != shape and not (shape[1] == 1 and value.shape == shape[:1]):
                raise ValueError(f"{name}: expected shape {shape}, got {value.shape}")
            target[:] = value.ravel(order="F")
        self._evaluate()
        if self._buffer.ret() != 0:
            raise RuntimeError(f"{self.function.name()} failed with code {self._buffer.ret()}")
        return {
            name: array.reshape(shape, order="F").copy()
            for name, array, shape in zip(
                self._names_out, self._outputs, self._out_shapes, strict=True
            )
        }


def load_kernels(
    config: KernelConfig, *, options: CompileOptions | None = None, force: bool = False
) -> Kernels:
    """Load (or on a miss derive, generate, compile and cache) the kernels of ``config``.

    Parameters
    ----------
    config
        The configuration.
    options
        C compiler options (default: :class:`CompileOptions`).
    force
        Rebuild even when the cache holds a valid entry.
    """
    options = options or CompileOptions()
    key = cache_key(config.key_parts(), options)

    def build() -> tuple[list[ca.Function], dict[str, np.ndarray]]:
        data = kernel_data(config)
        return build_functions(data), data.to_arrays()

    loaded = load_or_build(key, build, options=options, force=force)
    data = KernelData.from_arrays(dict(loaded.arrays))
    n = config.n_substructures
    mapped = {name: loaded.functions[name].map(n) for name in KERNEL_NAMES}
    return Kernels(
        config=config,
        data=data,
        key=loaded.key,
        compiled=loaded.compiled,
        records=dict(loaded.records),
        reused=loaded.reused,
        **mapped,
    )


def kernel_data(config: KernelConfig) -> KernelData:
    """Derive the modal basis of ``config`` (SymPy) and take the arrays the kernels need."""
    from derivation.basis import modal_basis

    basis: ModalBasis = modal_basis(config.props, config.modes, config.n_fe)
    length = float(config.props.length)
    plot_s = np.linspace(0.0, 1.0, config.n_plot)
    gauss_s, gauss_w = np.polynomial.legendre.leggauss(QUADRATURE_POINTS)
    gauss_s, gauss_w = 0.5 * (gauss_s + 1.0), 0.5 * gauss_w
    if config.damping_law == "modal":
        damping = basis.damping_matrix(
            "modal", ratio=config.damping_value, rotary_inertia=config.rotary_inertia
        )
    elif config.damping_law == "kelvin-voigt":
        damping = basis.damping_matrix("kelvin_voigt", beta=config.damping_value)
    else:
        damping = np.zeros_like(basis.stiffness)
    return KernelData(
        length=length,
        rho_J=float(config.props.rho_J) if config.rotary_inertia else 0.0,
        node_y=np.asarray(basis.node_y, dtype=float),
        node_shapes=np.asarray(basis.node_shapes, dtype=float),
        fe_mass=np.asarray(basis.fe_mass, dtype=float),
        stiffness=np.asarray(basis.stiffness, dtype=float),
        damping=np.asarray(damping, dtype=float),
        twist_integral=np.asarray(basis.twist_integral, dtype=float),
        twist_gram=np.asarray(basis.twist_gram, dtype=float),
        load_integral=np.asarray(basis.load_integral, dtype=float),
        frame_load_integral=np.asarray(basis.frame_load_integral, dtype=float),
        quadrature_y=gauss_s * length,
        quadrature_weights=gauss_w * length,
        quadrature_shapes=np.asarray(basis.shapes_at(gauss_s), dtype=float),
        plot_shapes=np.asarray(basis.shapes_at(plot_s), dtype=float),
        plot_y=plot_s * length,
    )


def build_functions(data: KernelData) -> list[ca.Function]:
    """The SX Functions of one substructure, in the order of :data:`KERNEL_NAMES`."""
    b = SECTION_SIZE + data.n_amplitudes
    x = ca.SX.sym("x", b)
    xd = ca.SX.sym("xd", b)
    a_in = ca.SX.sym("a", b)
    a0 = ca.SX.sym("a0", data.n_amplitudes)
    f = ca.SX.sym("f", 3)
    y = ca.SX.sym("y", b + SECTION_SIZE)
    yd = ca.SX.sym("yd", b + SECTION_SIZE)
    lam = ca.SX.sym("lam", SECTION_SIZE)
    xdd = ca.SX.sym("xdd", b)

    M = mass_matrix(x, data)
    T = kinetic_energy(x, xd, data)
    Qv = quadratic_velocity_force(x, xd, data)
    Qe = elastic_force(x, a0, data)
    U = -0.5 * ca.dot(Qe[SECTION_SIZE:], x[SECTION_SIZE:] - a0)
    Qd = ca.vertcat(ca.SX.zeros(SECTION_SIZE), -ca.mtimes(ca.DM(data.damping), xd[SECTION_SIZE:]))
    Qf = load_force(x, f, data)
    phi = constraint_residuals(y, data.length)
    phi_y = ca.jacobian(phi, y)
    gamma = ca.jtimes(ca.mtimes(phi_y, yd), y, yd)
    H = ca.hessian(ca.dot(lam, phi), y)[0]
    dQv_dx, dQv_dxd = quadratic_velocity_jacobians(x, xd, data)
    Q_rest = Qe + Qd + Qf  # linear in x and ẋ: its Jacobians by automatic differentiation
    Q = Qv + Q_rest
    # the fused kernels of the integrator's fast path: one call per Newton iteration and one
    # per tangent (the same expressions as the separate kernels, each Jacobian summed here)
    step_inputs = {"x": x, "xd": xd, "xdd": xdd, "a0": a0, "f": f, "y": y}

    def kernel(name, inputs, outputs):
        names_in = list(inputs)
        names_out = list(outputs)
        expressions = ca.cse([ca.densify(e) for e in outputs.values()])
        return ca.Function(name, list(inputs.values()), expressions, names_in, names_out)

    return [
        kernel("mass", {"x": x}, {"M": M}),
        kernel(
            "mass_product_jacobian",
            {"x": x, "a": a_in},
            {"dMa_dx": mass_product_jacobian(x, a_in, data)},
        ),
        kernel(
            "forces", {"x": x, "xd": xd, "a0": a0, "f": f}, {"Q": Q}
        ),  # the Newton residual's forces, without the Jacobians the tangent alone needs
        kernel(
            "inertial",
            {"x": x, "xd": xd},
            {"Qv": Qv, "dQv_dx": dQv_dx, "dQv_dxd": dQv_dxd},
        ),
        kernel("elastic", {"x": x, "a0": a0}, {"Qe": Qe, "dQe_dx": ca.jacobian(Qe, x)}),
        kernel("damping", {"xd": xd}, {"Qd": Qd, "dQd_dxd": ca.jacobian(Qd, xd)}),
        kernel("load", {"x": x, "f": f}, {"Qf": Qf, "dQf_dx": ca.jacobian(Qf, x)}),
        kernel("constraints", {"y": y}, {"phi": phi, "phi_y": phi_y}),
        kernel("constraint_terms", {"y": y, "yd": yd}, {"gamma": gamma}),
        kernel("constraint_hessian", {"y": y, "lam": lam}, {"H": H}),
        kernel("kinetic_energy", {"x": x, "xd": xd}, {"T": T}),
        kernel("strain_energy", {"x": x, "a0": a0}, {"U": U}),
        kernel("centreline", {"x": x}, {"r": centreline_points(x, data)}),
        kernel(
            "newton",
            step_inputs,
            {"r": inertia_force(x, xd, xdd, data) - Q_rest, "phi": phi, "phi_y": phi_y},
        ),
        kernel(
            "tangent",
            {**step_inputs, "lam": lam},
            {
                "M": M,
                "dQ_dx": dQv_dx + ca.jacobian(Q_rest, x),
                "dQ_dxd": dQv_dxd + ca.jacobian(Q_rest, xd),
                "dMa_dx": mass_product_jacobian(x, xdd, data),
                "H": H,
            },
        ),
    ]


def _split(x: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(r, A = [u v w], a) of a local vector x = [r, u, v, w, a, ...]."""
    rotation = ca.horzcat(x[3:6], x[6:9], x[9:12])
    return x[0:3], rotation, x[SECTION_SIZE:]


def _frame_offset(y: float, shapes: np.ndarray, a: ca.SX) -> ca.SX:
    """ȳ + S(y) a: a point of the centreline in frame components (eq. 1-2), m."""
    return ca.DM([0.0, y, 0.0]) + ca.mtimes(ca.DM(shapes), a)


@dataclass(frozen=True)
class NodalMatrices:
    """The nodal matrices X_j = [ξ_jᵀ ⊗ I₃, Ξ S_j], j = 0 … m, whose weights
    ξ_j = c [1, ȳ_j] + [0, S_j z] are affine in an amplitude vector z.

    B_j(x) = ∂r_j/∂x of the node positions r_j = r + A (ȳ_j + S_j a) is (c, z, Ξ) = (1, a, A)
    (eq. 15-16, :func:`velocity_matrices`); the Jacobian ∂(B_j w)/∂x, independent of x, is
    (0, w_a, [w_u w_v w_w]) (:func:`velocity_jacobians`).
    """

    #: c, the weight of the undeformed frame offsets [1, ȳ_j]
    offset: float
    #: z, (n_a,)
    amplitudes: ca.SX
    #: Ξ, (3, 3)
    rotation: ca.SX


def velocity_matrices(x: ca.SX) -> NodalMatrices:
    """B_j(x) = ∂r_j/∂x = [[1, ȳ_j + S_j a]ᵀ ⊗ I₃, A S_j] (eq. 15-16)."""
    _, rotation, a = _split(x)
    return NodalMatrices(offset=1.0, amplitudes=a, rotation=rotation)


def velocity_jacobians(w: ca.SX) -> NodalMatrices:
    """∂(B_j(x) w)/∂x = [[0, S_j w_a]ᵀ ⊗ I₃, [w_u w_v w_w] S_j]: B_j w = w_r + Σ_i
    (ȳ_j + S_j a)_i w_i + A S_j w_a is affine in a and in A, so it does not depend on x."""
    _, rotation, a = _split(w)
    return NodalMatrices(offset=0.0, amplitudes=a, rotation=rotation)


def _modal_displacements(z: ca.SX, data: KernelData) -> ca.SX:
    """[S_0 z … S_m z], (3, m+1): the modal displacements at the nodes of the amplitudes z
    (eq. 2, 14), frame components."""
    return ca.reshape(ca.mtimes(_sparse(_shape_rows(data)), z), 3, len(data.node_y))


def _shape_rows(data: KernelData) -> np.ndarray:
    """The node shapes as rows, (3(m+1), n_a): row 3j + p is S_j[p, :]."""
    return np.asarray(data.node_shapes).reshape(-1, data.n_amplitudes)


def _frame_weights(data: KernelData) -> np.ndarray:
    """C, (m+1, 4): row j = [1, ȳ_j] = [1, 0, y_j, 0]."""
    weights = np.zeros((len(data.node_y), 4))
    weights[:, 0], weights[:, 2] = 1.0, data.node_y
    return weights


def _weights(X: NodalMatrices, data: KernelData) -> ca.SX:
    """ξ, (m+1, 4): row j = c [1, ȳ_j] + [0, S_j z] of ``X``."""
    modal = ca.vertcat(ca.DM.zeros(1, len(data.node_y)), _modal_displacements(X.amplitudes, data))
    return X.offset * ca.DM(_frame_weights(data)) + modal.T


def nodal_velocities(x: ca.SX, z: ca.SX, data: KernelData) -> ca.SX:
    """B(x) z, (3(m+1),): v_j = B_j z = [z_r z_u z_v z_w] ξ_j + A S_j z_a stacked (eq. 15-16);
    with z = ẋ the node velocities, m/s."""
    B = velocity_matrices(x)
    section = ca.reshape(z[:SECTION_SIZE], 3, 4)
    V = ca.mtimes(section, _weights(B, data).T)
    return ca.vec(V + ca.mtimes(B.rotation, _modal_displacements(z[SECTION_SIZE:], data)))


def nodal_velocity_rate(xd: ca.SX, data: KernelData) -> ca.SX:
    """Ḃ ẋ, (3(m+1),): Ḃ_j ẋ = 2 [u̇ v̇ ẇ] S_j ȧ (eq. 19), m/s²."""
    _, rotation_rate, ad = _split(xd)
    return ca.vec(2.0 * ca.mtimes(rotation_rate, _modal_displacements(ad, data)))


def _transpose_times(x: ca.SX, g: ca.SX, data: KernelData) -> ca.SX:
    """B(x)ᵀ g, (b,), for g (3(m+1),) stacked per node: Σ_j B_jᵀ g_j = [G ξ (the r, u, v, w
    rows), Σ_j S_jᵀ Aᵀ g_j] with G = [g_0 … g_m] (3, m+1)."""
    B = velocity_matrices(x)
    G = ca.reshape(g, 3, len(data.node_y))
    modal = ca.mtimes(_sparse(_shape_rows(data)).T, ca.vec(ca.mtimes(B.rotation.T, G)))
    return ca.vertcat(ca.vec(ca.mtimes(G, _weights(B, data))), modal)


def _stacked_shapes(data: KernelData) -> np.ndarray:
    """Ŝ, (m+1, 3 n_a): row j is S_j in column-major order, Ŝ[j, p + 3l] = S_j[p, l]."""
    shapes = np.asarray(data.node_shapes)
    return shapes.transpose(0, 2, 1).reshape(shapes.shape[0], -1)


def _weighted_shapes(X: NodalMatrices, data: KernelData) -> ca.SX:
    """ξᵀ M_FEM Ŝ, (4, 3 n_a), of ``X`` (Ŝ of :func:`_stacked_shapes`): c Cᵀ M_FEM Ŝ plus the
    part linear in z, Σ_l z_l Σ_j [0, S_j[:, l]] (M_FEM Ŝ)_j, both summed over the nodes on
    the constants."""
    weighted = np.asarray(data.fe_mass) @ _stacked_shapes(data)
    # linear[i + 4c, l] = Σ_j ∂ξ_ji/∂z_l (M_FEM Ŝ)[j, c], ∂ξ_ji/∂z_l = S_j[i − 1, l] (i ≥ 1)
    shapes = np.asarray(data.node_shapes)
    linear = np.zeros((4, weighted.shape[1], data.n_amplitudes))
    linear[1:] = np.einsum("jil,jc->icl", shapes, weighted)
    linear = linear.transpose(1, 0, 2).reshape(-1, data.n_amplitudes)
    modal = ca.reshape(ca.mtimes(_sparse(linear), X.amplitudes), 4, weighted.shape[1])
    return X.offset * _sparse(_frame_weights(data).T @ weighted) + modal


def nodal_product(X: NodalMatrices, Y: NodalMatrices, data: KernelData) -> ca.SX:
    """Σ_jk M_FEM,jk X_jᵀ Y_k, (b, b), of the nodal matrices X_j = [ξ_jᵀ ⊗ I₃, Ξ S_j] and
    Y_k = [η_kᵀ ⊗ I₃, H S_k]: Bᵀ M_FEM B (eq. 18) and Bᵀ M_FEM ∂(B w)/∂x.

    The sums over the nodes are taken on the constants, once: with Ŝ of :func:`_stacked_shapes`
    and W_pq = Σ_jk M_FEM,jk S_j[p, :]ᵀ S_k[q, :] the blocks are

        [r u v w] × [r u v w]:  (ξᵀ M_FEM η) ⊗ I₃    (η = c_Y C + [0, S_k z_Y], C of
                                                :func:`_frame_weights`)
        [r u v w]_i × a:        H (ξᵀ M_FEM Ŝ)_i      (row i reshaped to 3 × n_a)
        a × [r u v w]_i:        (ηᵀ M_FEM Ŝ)_iᵀ Ξᵀ
        a × a:                  Σ_pq (Ξᵀ H)_pq W_pq

    which is the product Xᵀ (M_FEM ⊗ I₃) Y in a fraction of its operations.
    """
    n_a = data.n_amplitudes
    fe_mass = np.asarray(data.fe_mass)
    shapes = np.asarray(data.node_shapes)
    # W[l + n_a l', p + 3q] = W_pq[l, l'], the column-major vec of each W_pq
    gram = np.einsum("jk,jpl,kqr->rlqp", fe_mass, shapes, shapes).reshape(n_a * n_a, 9)
    left, right = _weighted_shapes(X, data), _weighted_shapes(Y, data)
    # ξᵀ M_FEM η = c_Y ξᵀ M_FEM C + [0, ξᵀ M_FEM [S_k z_Y]ᵀ]: the latter's row i is
    # (ξᵀ M_FEM Ŝ)_i reshaped to 3 × n_a, times z_Y
    own = ca.mtimes(_weights(X, data).T, _sparse(fe_mass @ _frame_weights(data)))
    modal_weights = [ca.mtimes(ca.reshape(left[i, :], 3, n_a), Y.amplitudes).T for i in range(4)]
    weights = Y.offset * own + ca.horzcat(ca.SX(4, 1), ca.vertcat(*modal_weights))
    frame = ca.kron(weights, ca.DM.eye(3))
    frame_modal = ca.vertcat(
        *[ca.mtimes(Y.rotation, ca.reshape(left[i, :], 3, n_a)) for i in range(4)]
    )
    modal_frame = ca.horzcat(
        *[ca.mtimes(ca.reshape(right[i, :], 3, n_a).T, X.rotation.T) for i in range(4)]
    )
    rotations = ca.vec(ca.mtimes(X.rotation.T, Y.rotation))
    modal = ca.reshape(ca.mtimes(_sparse(gram), rotations), n_a, n_a)
    return ca.blockcat([[frame, frame_modal], [modal_frame, modal]])


def _transpose_jacobian(moments: ca.SX, data: KernelData) -> ca.SX:
    """∂(B(x)ᵀ g)/∂x at a fixed g (3(m+1),), (b, b), from the moments of g,
    R = Σ_j g_j Ŝ_j (3, 3 n_a; Ŝ of :func:`_stacked_shapes`), R[:, i + 3l] = Σ_j g_j S_j[i, l].

    B_jᵀ g_j = [g_j, (ȳ_j + S_j a)_i g_j, S_jᵀ Aᵀ g_j] depends on x through a in its u, v, w
    rows and through A in its amplitude rows, both with R_i = Σ_j g_j S_j[i, :] (3 × n_a):
    the (u, v, w)_i × a block is R_i and the a × (u, v, w)_i block R_iᵀ. For g = M_FEM V
    with node vectors V_j = W η_j + H S_j w (W (3, 4), H (3, 3)) the moments are
    R = W (ηᵀ M_FEM Ŝ) + H ([S_0 w … S_m w] M_FEM Ŝ), both from :func:`_weighted_shapes`.
    """
    n_a = data.n_amplitudes
    blocks = [moments[:, i::3] for i in range(3)]
    return ca.blockcat(
        [
            [ca.SX(3, SECTION_SIZE + n_a)],
            [ca.horzcat(ca.SX(9, SECTION_SIZE), ca.vertcat(*blocks))],
            [ca.horzcat(ca.SX(n_a, 3), *[R_i.T for R_i in blocks], ca.SX(n_a, n_a))],
        ]
    )


def _spin_rate_gradient(x: ca.SX) -> ca.SX:
    """h(x), (b,): ½(u·ẇ − w·u̇) = h·ẋ, the frame's spin rate about v (MODEL.md §4)."""
    u, w = x[3:6], x[9:12]
    n_a = x.numel() - SECTION_SIZE
    return ca.vertcat(ca.SX.zeros(3), -0.5 * w, ca.SX.zeros(3), 0.5 * u, ca.SX.zeros(n_a))


def _fe_mass(data: KernelData) -> ca.DM:
    """M_FEM ⊗ I₃, (3(m+1), 3(m+1)), the linear elements' mass on the stacked v_j (eq. 11), kg."""
    return _sparse(np.kron(data.fe_mass, np.eye(3)))


def mass_matrix(x: ca.SX, data: KernelData) -> ca.SX:
    """M(x) = Bᵀ M_FEM B (eq. 18, by :func:`nodal_product`) + the section rotary-inertia mass
    ρJ (l h hᵀ + h τᵀ + τ hᵀ + G), (b, b), kg.

    Built from its upper triangle, so that it is symmetric to the last bit.
    """
    B = velocity_matrices(x)
    M = nodal_product(B, B, data)
    if data.rho_J != 0.0:
        h = _spin_rate_gradient(x)
        tau = ca.vertcat(ca.DM.zeros(SECTION_SIZE), ca.DM(data.twist_integral))
        gram = ca.diagcat(ca.DM.zeros(SECTION_SIZE, SECTION_SIZE), ca.DM(data.twist_gram))
        rotary = data.length * ca.mtimes(h, h.T) + ca.mtimes(h, tau.T)
        M = M + data.rho_J * (rotary + ca.mtimes(tau, h.T) + gram)
    return ca.triu(M) + ca.triu(M, False).T


def inertia_force(x: ca.SX, xd: ca.SX, xdd: ca.SX, data: KernelData) -> ca.SX:
    """M(x) ẍ − Q_v(x, ẋ), (b,), N: Lagrange's d/dt ∂T/∂ẋ − ∂T/∂x, without forming M.

    Line part Bᵀ M_FEM (B ẍ + Ḃ ẋ) (eq. 18-19), the nodal masses times the nodal
    accelerations, one product with Bᵀ; rotary part from :func:`mass_matrix` and
    :func:`quadratic_velocity_force`.
    """
    accelerations = nodal_velocities(x, xdd, data) + nodal_velocity_rate(xd, data)
    line = _transpose_times(x, ca.mtimes(_fe_mass(data), accelerations), data)
    return line + _rotary_mass_times(x, xdd, data) - _rotary_quadratic_velocity_force(x, xd, data)


def _rotary_mass_times(x: ca.SX, a: ca.SX, data: KernelData) -> ca.SX:
    """ρJ (l h (h·a) + h (τ·a) + τ (h·a) + G a), (b,): the rotary-inertia part of M(x) a."""
    if data.rho_J == 0.0:
        return ca.SX(x.numel(), 1)
    h = _spin_rate_gradient(x)
    tau = ca.vertcat(ca.DM.zeros(SECTION_SIZE), ca.DM(data.twist_integral))
    gram = ca.diagcat(ca.DM.zeros(SECTION_SIZE, SECTION_SIZE), ca.DM(data.twist_gram))
    h_a, tau_a = ca.dot(h, a), ca.dot(tau, a)
    return data.rho_J * (data.length * h * h_a + h * tau_a + tau * h_a + ca.mtimes(gram, a))


def mass_product_jacobian(x: ca.SX, a: ca.SX, data: KernelData) -> ca.SX:
    """∂(M(x) a)/∂x, (b, b), for a vector a independent of x.

    Line part: ∂(Bᵀ g)/∂x at g = M_FEM B a (:func:`_transpose_jacobian`, with
    B_j a = [a_r a_u a_v a_w] ξ_j + A S_j a_a) plus Bᵀ M_FEM ∂(B a)/∂x (:func:`nodal_product`,
    ∂(B a)/∂x independent of x); rotary part by automatic differentiation.
    """
    B, J = velocity_matrices(x), velocity_jacobians(a)
    section = ca.reshape(a[:SECTION_SIZE], 3, 4)
    moments = ca.mtimes(section, _weighted_shapes(B, data))
    moments += ca.mtimes(B.rotation, _weighted_shapes(J, data)[1:, :])
    line = nodal_product(B, J, data)
    rotary = ca.jacobian(_rotary_mass_times(x, a, data), x)
    return _transpose_jacobian(moments, data) + line + rotary


def kinetic_energy(x: ca.SX, xd: ca.SX, data: KernelData) -> ca.SX:
    """T(x, ẋ) = ½ vᵀ M_FEM v (eq. 17) + T_rot (MODEL.md §4), J."""
    v = nodal_velocities(x, xd, data)
    T = 0.5 * ca.dot(v, ca.mtimes(_fe_mass(data), v))
    return T + rotary_kinetic_energy(x, xd, data)


def rotary_kinetic_energy(x: ca.SX, xd: ca.SX, data: KernelData) -> ca.SX:
    """T_rot = ½ ρJ ∫₀ˡ ω_s² dy, ω_s = ½(u·ẇ − w·u̇) + Θ(y)·ȧ (MODEL.md §4), J."""
    spin = ca.dot(_spin_rate_gradient(x), xd)
    ad = xd[SECTION_SIZE:]
    twist = ca.dot(ca.DM(data.twist_integral), ad)
    quadratic = ca.dot(ad, ca.mtimes(ca.DM(data.twist_gram), ad))
    return 0.5 * data.rho_J * (data.length * spin**2 + 2.0 * spin * twist + quadratic)


def quadratic_velocity_force(x: ca.SX, xd: ca.SX, data: KernelData) -> ca.SX:
    """Q_v(x, ẋ), (b,), N (or N·m per amplitude unit).

    Line part −Bᵀ M_FEM Ḃ ẋ with Ḃ_j ẋ = 2 [u̇ v̇ ẇ] S_j ȧ (eq. 19); rotary part from
    Lagrange's equations by automatic differentiation, ∂T_rot/∂x − (∂²T_rot/∂ẋ∂x) ẋ.
    """
    g = ca.mtimes(_fe_mass(data), nodal_velocity_rate(xd, data))
    return _rotary_quadratic_velocity_force(x, xd, data) - _transpose_times(x, g, data)


def _rotary_quadratic_velocity_force(x: ca.SX, xd: ca.SX, data: KernelData) -> ca.SX:
    """∂T_rot/∂x − (∂²T_rot/∂ẋ∂x) ẋ, (b,): the rotary part of Q_v."""
    if data.rho_J == 0.0:
        return ca.SX(x.numel(), 1)
    T_rot = rotary_kinetic_energy(x, xd, data)
    return ca.gradient(T_rot, x) - ca.jtimes(ca.gradient(T_rot, xd), x, xd)


def quadratic_velocity_jacobians(x: ca.SX, xd: ca.SX, data: KernelData) -> tuple[ca.SX, ca.SX]:
    """(∂Q_v/∂x, ∂Q_v/∂ẋ), each (b, b).

    Line part: Ḃ ẋ = J(ẋ) ẋ with J(w) = ∂(B w)/∂x (:func:`velocity_jacobians`), independent
    of x and symmetric as a bilinear form (J(p) q = J(q) p), so ∂(Ḃ ẋ)/∂ẋ = 2 J(ẋ):
    ∂Q_v/∂x = ∂(Bᵀ g)/∂x at g = −M_FEM Ḃ ẋ (:func:`_transpose_jacobian`, with
    −Ḃ_j ẋ = [u̇ v̇ ẇ] S_j (−2ȧ)) and ∂Q_v/∂ẋ = −2 Bᵀ M_FEM J(ẋ) = Bᵀ M_FEM J(−2ẋ)
    (:func:`nodal_product`; the factor, exact, on ẋ rather than on the product); rotary part
    by automatic differentiation.
    """
    _, rotation_rate, _ = _split(xd)
    J = velocity_jacobians(-2.0 * xd)
    moments = ca.mtimes(rotation_rate, _weighted_shapes(J, data)[1:, :])
    line = nodal_product(velocity_matrices(x), J, data)
    rotary = _rotary_quadratic_velocity_force(x, xd, data)
    return (
        _transpose_jacobian(moments, data) + ca.jacobian(rotary, x),
        line + ca.jacobian(rotary, xd),
    )


def elastic_force(x: ca.SX, a0: ca.SX, data: KernelData) -> ca.SX:
    """Q_e = [0, −K (a − a0)], (b,), N or N·m (eq. 6-7)."""
    a = x[SECTION_SIZE:]
    return ca.vertcat(ca.SX.zeros(SECTION_SIZE), -ca.mtimes(ca.DM(data.stiffness), a - a0))


def load_force(x: ca.SX, f: ca.SX, data: KernelData) -> ca.SX:
    """Q_f = ∫₀ˡ (∂r/∂x)ᵀ f dy for a uniform global force per unit length f (eq. 21), N."""
    _, rotation, a = _split(x)
    c = ca.DM(data.frame_load_integral) + ca.mtimes(ca.DM(data.load_integral), a)
    modal = ca.mtimes(ca.DM(data.load_integral).T, ca.mtimes(rotation.T, f))
    return ca.vertcat(data.length * f, c[0] * f, c[1] * f, c[2] * f, modal)


def constraint_residuals(y: ca.SX, length: float) -> ca.SX:
    """Φ of one substructure, (12,), on y = [p, a, p_end] (docs/coordinates.md)."""
    r, u, v, w = y[0:3], y[3:6], y[6:9], y[9:12]
    a = y[SECTION_SIZE:-SECTION_SIZE]
    end = y[-SECTION_SIZE:]
    r_e, u_e, v_e, w_e = end[0:3], end[3:6], end[6:9], end[9:12]
    d = r_e - r
    phi_x = 0.5 * (ca.dot(w, v_e) - ca.dot(v, w_e))
    phi_y = 0.5 * (ca.dot(u, w_e) - ca.dot(w, u_e))
    phi_z = 0.5 * (ca.dot(v, u_e) - ca.dot(u, v_e))
    return ca.vertcat(
        a[0] - ca.dot(u, d),
        a[1] - ca.dot(w, d),
        a[2] - (ca.dot(v, d) - length),
        a[3] + phi_z,
        a[4] - phi_x,
        a[5] - phi_y,
        0.5 * (ca.dot(u_e, u_e) - 1.0),
        0.5 * (ca.dot(v_e, v_e) - 1.0),
        0.5 * (ca.dot(w_e, w_e) - 1.0),
        ca.dot(u_e, v_e),
        ca.dot(v_e, w_e),
        ca.dot(w_e, u_e),
    )


def centreline_points(x: ca.SX, data: KernelData) -> ca.SX:
    """r(y_k) = r + A (ȳ_k + S(y_k) a) at the plot stations, (3, n_plot), m (eq. 1)."""
    r, rotation, a = _split(x)
    points = [
        r + ca.mtimes(rotation, _frame_offset(float(y_k), shapes, a))
        for y_k, shapes in zip(data.plot_y, data.plot_shapes, strict=True)
    ]
    return ca.horzcat(*points)


def _sparse(matrix: np.ndarray) -> ca.DM:
    """A DM keeping only the nonzero entries of ``matrix``."""
    rows, cols = np.nonzero(matrix)
    return ca.DM.triplet(rows.tolist(), cols.tolist(), matrix[rows, cols].tolist(), *matrix.shape)
