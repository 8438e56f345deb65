# The documentation site: `make docs` builds it into site/ with --strict (a broken link, a missing
# page or a docstring that does not render fails the build; CI runs it after the tests).
site_name: symctl
site_description: Symbolic robot modelling (URDF -> CasADi via Featherstone) and honest controller comparison
docs_dir: docs
site_dir: site
strict: true
# the home page is README.md, and the API reference is generated: tools/docs_site.py
hooks:
  - tools/docs_site.py

validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - navigation.indexes
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - md_in_html
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # Sphinx roles (:class:`~symctl.x.Y`) in the docstrings -> cross-references / code
            extensions:
              - tools/griffe_roles.py:SphinxRoles
              - tools/griffe_generated.py:GeneratedMembers
            docstring_style: numpy
            filters: public
            members_order: source
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            show_submodules: false

nav:
  - Home: index.md
  - Tutorials:
      - From a URDF to verified CasADi functions and C: tutorials/urdf_to_c.md
      - A metaheuristic MPC against IPOPT on your problem: tutorials/mpc_vs_ipopt.md
      - Check an ESO / PID design before running it: tutorials/check_design.md
      - Your own comparison in one file: tutorials/own_comparison.md
  - User guide:
      - Architecture: architecture.md
      - Conventions: conventions.md
      - Robots: robots.md
      - The shipped URDFs: urdf.md
      - Comparing published models: compare.md
      - Code generation: codegen.md
      - Deployable controllers: deploy.md
      - Simulation: simulation.md
      - Actuators: actuators.md
      - NN-MPC: nnmpc.md
      - Optimizers: optimizers.md
      - Observers: observers.md
      - Stability checks: stability.md
      - Metrics: metrics.md
      - Identification: identification.md
      - Errors: errors.md
      - Scaling on a cluster: scaling.md
  - Studies:
      - Comparison studies as spec files: study_specs.md
      - Results and differences with the thesis: studies.md
      - Result pages: studies/index.md
  - Development:
      - Developers: developers.md
      - Testing: testing.md
      - Benchmarks: benchmarks.md
      - Changelog: changelog.md

# the published study runs' reports and tables are reached from studies/index.md (generated)
not_in_nav: |
  /studies/*/
