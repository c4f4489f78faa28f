"""Every notebook in notebooks/ runs top to bottom without an error, and is committed without outputs.

The notebooks run with nbclient on an ipykernel of the interpreter that runs pytest (``sys.executable``),
from a kernel spec written to a temporary folder: nothing is registered with Jupyter. The working directory
is ``notebooks/``. A new notebook in that folder is picked up by the parametrization, with no edit here.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import nbformat
import pytest
from jupyter_client.kernelspec import KernelSpecManager
from jupyter_client.manager import AsyncKernelManager
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError, CellTimeoutError

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))

#: Wall-clock budget [s] of one whole notebook (each is meant to run in well under a minute).
NOTEBOOK_TIMEOUT = 180.0

KERNEL_NAME = "defic-arm-test"


@pytest.fixture(scope="session")
def kernel_specs(tmp_path_factory: pytest.TempPathFactory) -> KernelSpecManager:
    """A kernel spec manager that knows one kernel: ipykernel on ``sys.executable``, in a temporary folder."""
    from ipykernel.kernelspec import write_kernel_spec

    root = tmp_path_factory.mktemp("kernels")
    write_kernel_spec(path=str(root / KERNEL_NAME))  # its kernel.json runs sys.executable -m ipykernel_launcher
    return KernelSpecManager(kernel_dirs=[str(root)], ensure_native_kernel=False)


def test_notebook_folder_has_notebooks() -> None:
    """notebooks/ holds at least one notebook (an empty folder would make the tests below pass vacuously)."""
    assert NOTEBOOKS, f"no .ipynb file in {NOTEBOOK_DIR}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_committed_without_outputs(path: Path) -> None:
    """No code cell carries outputs or an execution count: the repository stores the notebooks cleared."""
    nb = nbformat.read(path, as_version=4)
    code_cells = [(i, cell) for i, cell in enumerate(nb.cells) if cell.cell_type == "code"]
    dirty = [i for i, cell in code_cells if cell.outputs or cell.execution_count]
    assert not dirty, (
        f"{path.name}: cells {dirty} have outputs; clear them (in Jupyter: Edit > Clear Outputs of All Cells; or "
        "with nbformat: set every code cell's outputs to [] and execution_count to None)"
    )


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(path: Path, kernel_specs: KernelSpecManager) -> None:
    """The notebook executes top to bottom, from notebooks/, with no error and within NOTEBOOK_TIMEOUT."""
    nb = nbformat.read(path, as_version=4)
    deadline = time.monotonic() + NOTEBOOK_TIMEOUT
    client = NotebookClient(
        nb,
        km=AsyncKernelManager(kernel_name=KERNEL_NAME, kernel_spec_manager=kernel_specs),
        timeout_func=lambda cell: max(deadline - time.monotonic(), 0.1),  # one budget for the whole notebook
        resources={"metadata": {"path": str(NOTEBOOK_DIR)}},
        allow_errors=False,
    )
    start = time.monotonic()
    failure = None
    try:
        # cleanup_kc: shut the kernel down gracefully although we gave the manager (its atexit handlers run,
        # which stops the meshcat server a notebook may have started)
        client.execute(cleanup_kc=True)
    except CellTimeoutError:
        failure = f"{path.name} did not finish within {NOTEBOOK_TIMEOUT:g} s"
    except CellExecutionError as err:
        failure = f"{path.name} failed:\n{err}"
    if failure:
        pytest.fail(failure, pytrace=False)  # outside the except: no chained traceback
    elapsed = time.monotonic() - start
    assert elapsed < NOTEBOOK_TIMEOUT, f"{path.name} took {elapsed:.1f} s (budget {NOTEBOOK_TIMEOUT:g} s)"


def test_kernel_runs_this_interpreter(kernel_specs: KernelSpecManager) -> None:
    """The test kernel is the interpreter that runs the tests (so the notebooks see the same defic_arm)."""
    argv = kernel_specs.get_kernel_spec(KERNEL_NAME).argv
    assert Path(argv[0]).resolve() == Path(sys.executable).resolve(), argv
