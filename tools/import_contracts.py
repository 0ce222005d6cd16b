"""An import-linter contract on module *names*: modules named like this never import those.

import-linter's own wildcards match whole name segments (``boom_tools.*``); the rules of this
workspace are about the shape of a name (``*_node`` wrappers, ``ros_*`` glue), so this contract
takes fnmatch patterns:

    [[tool.importlinter.contracts]]
    name = "pure modules import no ROS"
    type = "by_name"
    modules = ["boom_*.*"]
    except_modules = ["*_node", "*.ros_*"]
    forbidden = ["rclpy", "*_msgs"]

Every module matching ``modules`` and none of ``except_modules`` must reach no module matching
``forbidden`` through any chain of imports (direct or indirect), other than itself. Run by
``make lint`` (``lint-imports`` with this folder on PYTHONPATH).
"""

from __future__ import annotations

from fnmatch import fnmatchcase
from typing import Any

from importlinter.application import output
from importlinter.domain import fields
from importlinter.domain.contract import Contract, ContractCheck

__all__ = ["ModuleNameContract"]


def _matches(module: str, patterns: list[str]) -> bool:
    return any(fnmatchcase(module, p) for p in patterns)


class ModuleNameContract(Contract):
    """Modules named like ``modules`` (less ``except_modules``) never import ``forbidden``."""

    modules = fields.ListField(subfield=fields.StringField())
    except_modules = fields.ListField(subfield=fields.StringField(), required=False)
    forbidden = fields.ListField(subfield=fields.StringField())

    def check(self, graph: Any, verbose: bool) -> ContractCheck:
        """Every chain from a source module to a forbidden one breaks the contract."""
        del verbose
        exceptions = list(self.except_modules or [])  # type: ignore[call-overload]
        sources = sorted(m for m in graph.modules if _matches(m, self.modules)  # type: ignore[arg-type]
                         and not _matches(m, exceptions))
        targets = sorted(m for m in graph.modules if _matches(m, self.forbidden))  # type: ignore[arg-type]
        broken = []
        for source in sources:
            for target in targets:
                if target == source:
                    continue
                chain = graph.find_shortest_chain(importer=source, imported=target)
                if chain:
                    broken.append(list(chain))
        return ContractCheck(kept=not broken, metadata={"chains": broken,
                                                        "sources": len(sources)})

    def render_broken_contract(self, check: ContractCheck) -> None:
        """One line per chain: importer -> ... -> forbidden module."""
        for chain in check.metadata["chains"]:
            output.print_error(" -> ".join(chain))
        output.new_line()
