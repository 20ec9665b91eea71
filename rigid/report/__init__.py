"""rigid.report"""

__all__: list[str] = []
