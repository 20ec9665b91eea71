"""rigid.diagnose"""

__all__: list[str] = []
