"""The job engine: the queue's tables, claiming and fenced writes, job kinds and the workers.

``models`` holds the tables (jobs, results, histories) and ``histories`` their binary codec;
``outcomes`` what a handler returns; ``kinds`` the registry and the context a handler gets;
``queue`` every statement on the jobs table; ``worker`` the processes that run the handlers;
``simulation`` the built-in kind. The HTTP resources (``service.jobs`` and its siblings) sit
above this package and only call it; it imports nothing of theirs.
"""
