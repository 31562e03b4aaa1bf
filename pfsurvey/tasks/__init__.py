"""The pipeline's stages: each module wraps one algorithm as a ``@stage``.

The decorator and the registry are `pfsurvey.pipeline.registry`; docs/architecture.md lists
where each stage lives.
"""
