"""Type stubs for the C++ core (pybind11 module umdms._core, or umdms._core_x86_64_v3 in its place)."""
import numpy as np
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]

build: str  # "baseline" or "x86-64-v3": the instruction set the module was compiled for
MASS: int
FORCES: int
TANGENT: int
CONSTRAINTS: int
CONSTRAINT_RATE: int
OUTPUTS: int
ALL: int

class Coord:
    @staticmethod
    def free(index: int) -> Coord: ...
    @staticmethod
    def fixed(value: float) -> Coord: ...
    index: int
    value: float
    is_free: bool

class Point:
    def __init__(self, x: Coord, y: Coord, theta: Coord, offset: ArrayLike) -> None: ...

# The item kinds, one class each (cpp/include/umdms/model.hpp); arguments by position or by name.
kinds: tuple[str, ...]  # their record names, in registry order: "rigid_body", "hinge", ...

class _Item:
    kind: str               # record name, an entry of `kinds`
    role: str               # "element", "constraint", "input" or "output"
    arguments: tuple[str, ...]  # the constructor's argument names, in order

class RigidBody(_Item):
    def __init__(self, x: Coord, y: Coord, theta: Coord, mass: float, com: ArrayLike, inertia: float) -> None: ...
class PointMass(_Item):
    def __init__(self, x: Coord, y: Coord, mass: float) -> None: ...
class RotationalSpring(_Item):
    def __init__(self, a: Coord, b: Coord, stiffness: float, damping: float, rest_angle: float) -> None: ...
class TranslationalSpring(_Item):
    def __init__(self, a: Point, b: Point, stiffness: float, damping: float, rest_length: float) -> None: ...
class Beam(_Item):
    def __init__(self, ax: Coord, ay: Coord, atheta: Coord, bx: Coord, by: Coord, btheta: Coord, length: float,
                 EA: float, GA: float, EI: float, rhoA: float, rhoI: float, damping: float) -> None: ...
class Weld(_Item):
    def __init__(self, ax: Coord, ay: Coord, atheta: Coord, bx: Coord, by: Coord, btheta: Coord, offset: ArrayLike,
                 angle: float) -> None: ...
class RigidOffset(_Item):
    def __init__(self, tx: Coord, ty: Coord, rx: Coord, ry: Coord, rtheta: Coord, offset: ArrayLike) -> None: ...
class Hinge(_Item):
    def __init__(self, ax: Coord, ay: Coord, bx: Coord, by: Coord) -> None: ...
class FixedCoordinate(_Item):
    def __init__(self, c: Coord, value: float) -> None: ...
class Slider(_Item):
    def __init__(self, x: Coord, y: Coord, origin: ArrayLike, normal: ArrayLike) -> None: ...
class ForceInput(_Item):
    def __init__(self, index: int) -> None: ...
class TorqueInput(_Item):
    def __init__(self, driven: int, reaction: int = -1) -> None: ...
class CoordinateOutput(_Item):
    def __init__(self, c: Coord) -> None: ...
class PointOutput(_Item):
    def __init__(self, p: Point) -> None: ...
class LinearOutput(_Item):
    def __init__(self, index: list[int], weight: list[float]) -> None: ...  # y = Σ weight[k] q[index[k]]

class ModelDescription:
    def __init__(self, nq: int) -> None: ...  # 1 <= nq <= 16384
    gravity: F64
    nq: int
    n_constraints: int
    n_inputs: int
    n_outputs: int
    def add(self, item: _Item) -> None: ...  # one item (Hinge, ForceInput, ...); rows in call order

class Model:
    def __init__(self, description: ModelDescription) -> None: ...
    nq: int
    n_constraints: int
    n_inputs: int
    n_outputs: int
    input_matrix: F64
    def to_text(self) -> str: ...

def model_from_text(text: str) -> Model: ...

class ModelData:
    def __init__(self, model: Model) -> None: ...
    M: F64
    g: F64
    Kt: F64
    Ct: F64
    Phi: F64
    B: F64
    dBv_dq: F64
    dHv_dq: F64
    y: F64
    D: F64
    dDv_dq: F64

def evaluate(model: Model, data: ModelData, q: ArrayLike, v: ArrayLike, a: ArrayLike, lam: ArrayLike,
             t: float, request: int) -> None: ...

class KinematicsResult:
    q: F64
    converged: bool
    iterations: int
    residual: float
    message: str

class EquilibriumResult:
    q: F64
    lam: F64
    u: F64
    converged: bool
    iterations: int
    residual: float
    message: str

class EquilibriumRate:
    q_dot: F64
    lam_dot: F64
    u_dot: F64
    ok: bool
    message: str

class ZeroDynamics:
    lam: F64
    u: F64
    N: F64
    W: F64
    Mz: F64
    Cz: F64
    Kz: F64
    poles: NDArray[np.complex128]
    ok: bool
    message: str

def solve_kinematics(model: Model, y_d: ArrayLike, q_guess: ArrayLike, newton: NewtonSettings = ...
                     ) -> KinematicsResult: ...
def solve_static_equilibrium(model: Model, y_d: ArrayLike, t: float, q_guess: ArrayLike,
                             newton: NewtonSettings = ...) -> EquilibriumResult: ...
def equilibrium_rate(model: Model, q: ArrayLike, lam: ArrayLike, y_d_dot: ArrayLike, t: float
                     ) -> EquilibriumRate: ...
def zero_dynamics(model: Model, q: ArrayLike, t: float = ..., rest_tol: float = ...) -> ZeroDynamics: ...

class RigidMotion:
    q: F64
    v: F64
    u: F64
    lam: F64
    ok: bool
    failed_index: int
    message: str

def rigid_motion(model: Model, t: ArrayLike, Y: ArrayLike, Ydot: ArrayLike, q_guess: ArrayLike,
                 newton: NewtonSettings = ...) -> RigidMotion: ...
def outputs(model: Model, Q: ArrayLike) -> F64: ...
def beam_strain_energy(model: Model, beams: list[int], Q: ArrayLike) -> tuple[F64, F64]: ...

class GeneralizedAlpha:
    def __init__(self, rho_inf: float) -> None: ...
    rho_inf: float
    alpha_m: float
    alpha_f: float
    gamma: float
    beta: float

class StepState:
    q: F64
    v: F64
    vdot: F64
    a: F64
    lam: F64
    t: float

class StepReport:
    converged: bool
    iterations: int
    residual: float

class Stepper:
    def __init__(self, model: Model, settings: IntegrationSettings) -> None: ...
    def start(self, q: ArrayLike, v: ArrayLike, t: float, u: ArrayLike) -> StepState: ...
    def shift_start(self, state: StepState, u: ArrayLike, u_rate: ArrayLike) -> None: ...
    def step(self, state: StepState, u_next: ArrayLike) -> StepReport: ...

def simulate(model: Model, q0: ArrayLike, v0: ArrayLike, t0: float, inputs: ArrayLike,
             settings: IntegrationSettings) -> tuple[dict[str, F64], dict[str, object]]: ...
def shooting_interval(model: Model, q0: ArrayLike, v0: ArrayLike, u0: ArrayLike, u1: ArrayLike, t0: float, steps: int,
                      settings: IntegrationSettings, sensitivities: bool = ..., store_steps: bool = ...
                      ) -> dict[str, object]: ...
def project_state(model: Model, q: ArrayLike, v: ArrayLike, newton: NewtonSettings = ...
                  ) -> tuple[F64, F64, bool, str]: ...

def step_matrix_pattern(model: Model) -> tuple[float, bool]: ...
def step_states_bytes(model: Model, steps: int) -> int:
    """Heap bytes of the states (q, v, vdot, lambda) of steps + 1 step times."""
    ...

class NewtonSettings:
    """A Newton iteration's stop: tol (a length) and max_iter; linear_algebra: the LU of the
    integrator's step ("auto", "dense" or "sparse")."""
    def __init__(self, *, tol: float = ..., max_iter: int = ..., linear_algebra: str = ...) -> None: ...
    tol: float
    max_iter: int
    linear_algebra: str

class RadauIIA:
    """The Butcher tableau of the s-stage Radau IIA method, s = 1, 2 or 3."""
    def __init__(self, stages: int) -> None: ...
    stages: int
    A: np.ndarray
    c: np.ndarray

class IntegrationSettings:
    """Constant step h; method 'generalized-alpha' (from rho_inf) or 'radau-iia' (stages 1, 2 or 3)."""
    def __init__(self, *, h: float = ..., rho_inf: float = ..., newton: NewtonSettings = ...,
                 method: str = ..., stages: int = ...) -> None: ...
    h: float
    rho_inf: float
    newton: NewtonSettings
    method: str
    stages: int

class ShootingSettings:
    """Direct multiple shooting: N intervals of M steps (method) over [t0, tf]."""
    def __init__(self, *, N: int = ..., M: int = ..., t0: float = ..., tf: float = ..., rho_inf: float = ...,
                 newton: NewtonSettings = ..., threads: int = ..., dynamic_schedule: bool = ...,
                 method: str = ..., stages: int = ...) -> None: ...
    N: int
    M: int
    t0: float
    tf: float
    rho_inf: float
    newton: NewtonSettings
    threads: int
    dynamic_schedule: bool
    method: str
    stages: int

class TranscriptionSettings:
    """Direct transcription: K steps (method) over [t0, tf]."""
    def __init__(self, *, K: int = ..., t0: float = ..., tf: float = ..., rho_inf: float = ...,
                 method: str = ..., stages: int = ...) -> None: ...
    K: int
    t0: float
    tf: float
    rho_inf: float
    method: str
    stages: int

# (a (2r+s), b (nodes), weight, terminal), or (empty, empty, weight, terminal, beams) for the strain
# energy of the beam elements `beams` (InverseDynamicsProblem.objective_terms builds them).
ObjectiveTerm = tuple[ArrayLike, ArrayLike, float, bool] | tuple[ArrayLike, ArrayLike, float, bool, list[int]]

class ShootingNLP:
    def __init__(self, model: Model, settings: ShootingSettings, y_d: ArrayLike,
                 objective: list[ObjectiveTerm]) -> None: ...
    settings: ShootingSettings
    @staticmethod
    def memory_bytes(model: Model, settings: ShootingSettings) -> int: ...
    @staticmethod
    def jacobian_nonzeros(model: Model, N: int) -> int: ...
    n_variables: int
    n_constraints: int
    n_nonzeros: int
    step: float
    def jacobian_structure(self) -> tuple[NDArray[np.int32], NDArray[np.int32]]: ...
    def evaluate(self, x: ArrayLike, with_jacobian: bool = ...) -> dict[str, object]: ...
    def objective(self, x: ArrayLike) -> tuple[float, F64]: ...
    def objective_hessian(self, x: ArrayLike) -> F64:
        """The objective's Gauss-Newton Hessian at x, node by node: (N+1, 2r+s, 2r+s)."""
        ...
    def dense(self, x: ArrayLike) -> dict[str, object]: ...

class TranscriptionNLP:
    def __init__(self, model: Model, settings: TranscriptionSettings, y_d: ArrayLike, objective: list[ObjectiveTerm],
                 ydot_d0: ArrayLike | None = None) -> None: ...
    n_variables: int
    n_constraints: int
    n_nonzeros: int
    step: float
    variables_per_step: int
    @staticmethod
    def jacobian_nonzeros(model: Model, K: int, scheme: TranscriptionSettings = ...) -> int: ...
    @staticmethod
    def memory_bytes(model: Model, settings: TranscriptionSettings) -> int: ...
    def jacobian_structure(self) -> tuple[NDArray[np.int32], NDArray[np.int32]]: ...
    def evaluate(self, x: ArrayLike, with_jacobian: bool = ...) -> dict[str, object]: ...
    def objective(self, x: ArrayLike) -> tuple[float, F64]: ...


def sparse_solve(n: int, rows: NDArray[np.int32], cols: NDArray[np.int32], values: F64, rhs: F64) -> F64:
    """x (n) of A x = rhs for the n × n triplets (rows, cols, values) of A (duplicates summed), sparse LU."""
    ...

class EqualityKKT:
    """[B Jᵀ; J 0] of an equality-constrained SQP step, B = σI − W C Wᵀ: J is m × n (m ≤ n) with the
    triplet pattern (rows, cols) of nnz entries; threads for the block products of factorize."""
    @staticmethod
    def factor_bytes(groups: int, rows: int, dense_columns: int, panel_rows: int) -> int: ...
    def __init__(self, m: int, n: int, rows: NDArray[np.int32], cols: NDArray[np.int32], threads: int = 1) -> None: ...
    n_variables: int
    n_constraints: int
    n_nonzeros: int
    group_sizes: list[int]
    panel_rows: list[int]  # rows (variables) of each group's panel in the QR of Jᵀ
    orthogonal: bool  # the last factorization is the QR of the scaled Jᵀ
    factorization: str  # "automatic" (Cholesky of J Jᵀ, the QR where it falls short), "cholesky" or "qr"
    min_pivot: float
    max_dense_columns: int
    def factorize(self, values: F64) -> bool: ...  # values (nnz,) in triplet order; False: J rank-deficient
    def set_hessian(self, sigma: float, W: F64, C_inv: F64) -> bool: ...  # W (n, k), C_inv (k, k)
    def solve(self, r1: F64, r2: F64, refine: int = 2) -> tuple[F64, F64, float]: ...  # (n, p), (m, p) → a, b, error
    def least_squares_multipliers(self, g: F64, refine: int = 2) -> F64: ...  # g (n,) → λ (m,)
    def multiply(self, x: F64) -> F64: ...  # J x (m,)
    def multiply_transpose(self, y: F64) -> F64: ...  # Jᵀ y (n,)
    @staticmethod
    def transpose_times(rows: NDArray[np.int32], cols: NDArray[np.int32], values: F64, y: F64, n: int) -> F64: ...
