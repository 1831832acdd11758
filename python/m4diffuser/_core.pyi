"""Type stubs of the Rust extension module."""

__version__: str

def scenes() -> list[str]:
    """Names of the scenes the package ships."""
