"""Task functions (``studies.task.TaskFunction``), one module per kind of work.

- ``simulation``: a scene run by a method (``sphch.run.simulate``);
- ``operators``: a method's discrete Laplacian, biharmonic and resolvent on a smooth
  periodic function, against the closed form;
- ``stability``: the largest stable time step of a scheme, by bisection.
"""
