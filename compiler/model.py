"""The resolved program (what lint rules see) and the result of a compile."""
from __future__ import annotations

from typing import TYPE_CHECKING, Callable, TypeVar

from animotion.diagnostics import Diagnostic
from animotion.dsl import ast
from animotion.records import Record

if TYPE_CHECKING:
    from animotion.runtime.plan import Plan

T = TypeVar("T")


class Model(Record):
    """Every declaration of a program and its imports, by namespace, in source order.

    Each table maps a name to its *first* definition (duplicates are reported
    by the resolver and left out). `decls` is every declaration, imports first
    (depth first), then the main file's, as the lowering visits them.
    """

    _fields = ("main_path", "modules", "decls", "robot", "dofs", "inputs", "noises", "functions", "actions",
               "behaviours", "inhibits", "needs", "filters", "scenes", "broken")
    main_path: str
    modules: list[ast.Module]
    decls: list[ast.Decl]
    robot: ast.Robot | None
    dofs: dict[str, ast.Dof]
    inputs: dict[str, ast.InputDecl]
    noises: dict[str, ast.NoiseDecl]
    functions: dict[str, ast.FunctionDecl]
    actions: dict[str, ast.ActionDecl]
    behaviours: dict[str, ast.BehaviourDecl]
    inhibits: list[ast.InhibitDecl]
    needs: dict[str, ast.NeedDecl]
    filters: dict[str, ast.FilterDecl]
    scenes: dict[str, ast.SceneDecl]
    # (keyword, name) of statements lost to syntax errors: not reported again as unknown
    broken: set[tuple[str, str]]

    def __init__(
        self,
        main_path: str,
        modules: list[ast.Module] | None = None,
        decls: list[ast.Decl] | None = None,
        robot: ast.Robot | None = None,
        dofs: dict[str, ast.Dof] | None = None,
        inputs: dict[str, ast.InputDecl] | None = None,
        noises: dict[str, ast.NoiseDecl] | None = None,
        functions: dict[str, ast.FunctionDecl] | None = None,
        actions: dict[str, ast.ActionDecl] | None = None,
        behaviours: dict[str, ast.BehaviourDecl] | None = None,
        inhibits: list[ast.InhibitDecl] | None = None,
        needs: dict[str, ast.NeedDecl] | None = None,
        filters: dict[str, ast.FilterDecl] | None = None,
        scenes: dict[str, ast.SceneDecl] | None = None,
        broken: set[tuple[str, str]] | None = None,
    ):
        # a table not given starts empty, a fresh one each (what the dataclass's default factories gave)
        self.main_path = main_path
        self.modules = [] if modules is None else modules
        self.decls = [] if decls is None else decls
        self.robot = robot
        self.dofs = {} if dofs is None else dofs
        self.inputs = {} if inputs is None else inputs
        self.noises = {} if noises is None else noises
        self.functions = {} if functions is None else functions
        self.actions = {} if actions is None else actions
        self.behaviours = {} if behaviours is None else behaviours
        self.inhibits = [] if inhibits is None else inhibits
        self.needs = {} if needs is None else needs
        self.filters = {} if filters is None else filters
        self.scenes = {} if scenes is None else scenes
        self.broken = set() if broken is None else broken

    def derived(self, key: str, compute: Callable[[Model], T]) -> T:
        """`compute(self)`, once per model: what several passes or lint rules derive from the
        whole program (each a walk over every expression). Computed again if `decls` was
        replaced or grew meanwhile (a model is complete once `resolve.build_model` returns)."""
        cached = self.__dict__.get("_derived_" + key)
        if cached is None or cached[0] is not self.decls or cached[1] != len(self.decls):
            cached = self.__dict__["_derived_" + key] = (self.decls, len(self.decls), compute(self))
        return cached[2]

    def is_broken(self, name: str, *keywords: str) -> bool:
        return any((k, name) in self.broken for k in keywords)

    def defined_in_main(self, decl) -> bool:
        return decl.span.path == self.main_path


class CompileResult(Record):
    _fields = ("plan", "diagnostics", "sources", "model")
    plan: "Plan | None"  # None when there are errors
    diagnostics: list[Diagnostic]
    sources: dict[str, str]  # path -> text, for caret rendering
    model: Model | None

    def __init__(self, plan: "Plan | None", diagnostics: list[Diagnostic], sources: dict[str, str], model: Model | None = None):
        self.plan = plan
        self.diagnostics = diagnostics
        self.sources = sources
        self.model = model

    @property
    def has_errors(self) -> bool:
        return any(d.is_error for d in self.diagnostics)
