# Prefect 3 deployment of the rockcat reprocessing flow.
# Apply from the repository root (the entrypoint and the pull step are relative to it):
#   prefect deploy --prefect-file deploy/prefect.yaml --all
# Edit `parameters` for your archive roots and catalogue; `workers: null` sizes the
# local Dask cluster to the machine, `dask_address` uses a running scheduler.
name: rockcat
prefect-version: 3.0.0

pull:
  - prefect.deployments.steps.set_working_directory:
      directory: "{{ $PWD }}"

deployments:
  - name: nightly
    description: Nightly reprocessing of the mission archives into the rock catalogue.
    entrypoint: workflows/flow.py:reprocess
    tags: [rockcat]
    parameters:
      roots: ["/data/archives/mer", "/data/archives/tof"]
      catalog: "/data/rockcat-catalog"
      config: null
      workers: null
      dask_address: null
      force: false
      retry_failed: false  # input failures wait for a changed input; infrastructure failures are retried anyway
    schedules:
      - cron: "0 2 * * *"
        timezone: "UTC"
        active: true
    work_pool:
      name: rockcat-process
      job_variables: {}
