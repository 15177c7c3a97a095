from setuptools import find_packages, setup

package_name = 'kcs_experiments'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='KCS autopilot maintainers',
    maintainer_email='maintainers@kcs-autopilot.org',
    description='Scenario runner, comparison of recordings and report, the main job.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'run_scenario = kcs_experiments.scenario_runner:main',
            'compare = kcs_experiments.compare:main',
            'demo = kcs_experiments.demo:main',
        ],
    },
)
